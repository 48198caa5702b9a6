// A small SVG writer for the CLI's figures (polar diagrams now, study plots later). Hand-written
// because the figures are a few lines and shapes; no Debian or npm library produces SVG from C++.
#pragma once

#include <string>
#include <vector>

namespace wxroute::cli {

class Svg {
 public:
  Svg(double width, double height);
  void Line(double x1, double y1, double x2, double y2, const std::string& stroke, double width,
            const std::string& dash = "");
  void Polyline(const std::vector<std::pair<double, double>>& points, const std::string& stroke,
                double width);
  void Circle(double cx, double cy, double r, const std::string& stroke, double width,
              const std::string& fill = "none", const std::string& dash = "");
  // anchor: "start", "middle", "end".
  void Text(double x, double y, const std::string& text, double size,
            const std::string& anchor = "start", const std::string& fill = "#222");
  std::string str() const;

  // A qualitative palette of distinguishable colours, cycled.
  static std::string Colour(size_t i);

 private:
  double width_, height_;
  std::string body_;
};

// Escapes &, <, >, " for SVG text.
std::string SvgEscape(const std::string& s);

}  // namespace wxroute::cli
