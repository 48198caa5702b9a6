// A small SVG writer for figures (polar diagrams, study plots). Hand-written
// because the figures are a few lines and shapes; no Debian or npm library produces SVG from C++.
#pragma once

#include <string>
#include <vector>

namespace wxroute {

class Svg {
 public:
  Svg(double width, double height);
  void Line(double x1, double y1, double x2, double y2, const std::string& stroke, double width,
            const std::string& dash = "");
  void Polyline(const std::vector<std::pair<double, double>>& points, const std::string& stroke,
                double width);
  void Circle(double cx, double cy, double r, const std::string& stroke, double width,
              const std::string& fill = "none", const std::string& dash = "");
  // The same polyline dashed (an SVG stroke-dasharray such as "6,4"); no dash when empty.
  void Polyline(const std::vector<std::pair<double, double>>& points, const std::string& stroke,
                double width, const std::string& dash);
  // A closed polygon filled with `fill` at `fill_opacity` (0..1), outlined when `stroke` is not
  // "none".
  void Polygon(const std::vector<std::pair<double, double>>& points, const std::string& fill,
               double fill_opacity, const std::string& stroke = "none", double width = 0);
  // An axis-aligned rectangle with its top-left corner at (x, y).
  void Rect(double x, double y, double w, double h, const std::string& stroke, double width,
            const std::string& fill = "none");
  // anchor: "start", "middle", "end".
  void Text(double x, double y, const std::string& text, double size,
            const std::string& anchor = "start", const std::string& fill = "#222");
  // Text rotated by `degrees` (clockwise, as in SVG) about its anchor point (x, y); -90 writes
  // upwards, for a vertical axis label.
  void RotatedText(double x, double y, double degrees, const std::string& text, double size,
                   const std::string& anchor = "middle", const std::string& fill = "#222");
  std::string str() const;

  // A qualitative palette of distinguishable colours, cycled.
  static std::string Colour(size_t i);

 private:
  double width_, height_;
  std::string body_;
};

// Escapes &, <, >, " for SVG text.
std::string SvgEscape(const std::string& s);

}  // namespace wxroute
