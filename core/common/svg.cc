#include "core/common/svg.h"

#include "absl/strings/str_format.h"

namespace wxroute {

std::string SvgEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

Svg::Svg(double width, double height) : width_(width), height_(height) {}

void Svg::Line(double x1, double y1, double x2, double y2, const std::string& stroke, double width,
               const std::string& dash) {
  body_ += absl::StrFormat(
      "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\" stroke=\"%s\" "
      "stroke-width=\"%.2f\"%s/>\n",
      x1, y1, x2, y2, stroke, width,
      dash.empty() ? std::string() : absl::StrFormat(" stroke-dasharray=\"%s\"", dash));
}

void Svg::Polyline(const std::vector<std::pair<double, double>>& points, const std::string& stroke,
                   double width) {
  std::string pts;
  for (const auto& [x, y] : points) pts += absl::StrFormat("%.2f,%.2f ", x, y);
  body_ += absl::StrFormat(
      "<polyline points=\"%s\" fill=\"none\" stroke=\"%s\" stroke-width=\"%.2f\" "
      "stroke-linejoin=\"round\"/>\n",
      pts, stroke, width);
}

void Svg::Polyline(const std::vector<std::pair<double, double>>& points, const std::string& stroke,
                   double width, const std::string& dash) {
  std::string pts;
  for (const auto& [x, y] : points) pts += absl::StrFormat("%.2f,%.2f ", x, y);
  body_ += absl::StrFormat(
      "<polyline points=\"%s\" fill=\"none\" stroke=\"%s\" stroke-width=\"%.2f\" "
      "stroke-linejoin=\"round\"%s/>\n",
      pts, stroke, width,
      dash.empty() ? std::string() : absl::StrFormat(" stroke-dasharray=\"%s\"", dash));
}

void Svg::Polygon(const std::vector<std::pair<double, double>>& points, const std::string& fill,
                  double fill_opacity, const std::string& stroke, double width) {
  std::string pts;
  for (const auto& [x, y] : points) pts += absl::StrFormat("%.2f,%.2f ", x, y);
  body_ += absl::StrFormat(
      "<polygon points=\"%s\" fill=\"%s\" fill-opacity=\"%.3f\" stroke=\"%s\" "
      "stroke-width=\"%.2f\"/>\n",
      pts, fill, fill_opacity, stroke, width);
}

void Svg::Rect(double x, double y, double w, double h, const std::string& stroke, double width,
               const std::string& fill) {
  body_ += absl::StrFormat(
      "<rect x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\" stroke=\"%s\" "
      "stroke-width=\"%.2f\" fill=\"%s\"/>\n",
      x, y, w, h, stroke, width, fill);
}

void Svg::Circle(double cx, double cy, double r, const std::string& stroke, double width,
                 const std::string& fill, const std::string& dash) {
  body_ += absl::StrFormat(
      "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\" stroke=\"%s\" stroke-width=\"%.2f\" "
      "fill=\"%s\"%s/>\n",
      cx, cy, r, stroke, width, fill,
      dash.empty() ? std::string() : absl::StrFormat(" stroke-dasharray=\"%s\"", dash));
}

void Svg::Text(double x, double y, const std::string& text, double size, const std::string& anchor,
               const std::string& fill) {
  body_ += absl::StrFormat(
      "<text x=\"%.2f\" y=\"%.2f\" font-size=\"%.1f\" text-anchor=\"%s\" fill=\"%s\" "
      "font-family=\"sans-serif\">%s</text>\n",
      x, y, size, anchor, fill, SvgEscape(text));
}

void Svg::RotatedText(double x, double y, double degrees, const std::string& text, double size,
                      const std::string& anchor, const std::string& fill) {
  body_ += absl::StrFormat(
      "<text x=\"%.2f\" y=\"%.2f\" font-size=\"%.1f\" text-anchor=\"%s\" fill=\"%s\" "
      "font-family=\"sans-serif\" transform=\"rotate(%.1f %.2f %.2f)\">%s</text>\n",
      x, y, size, anchor, fill, degrees, x, y, SvgEscape(text));
}

std::string Svg::str() const {
  return absl::StrFormat(
             "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg "
             "xmlns=\"http://www.w3.org/2000/svg\" "
             "width=\"%.0f\" height=\"%.0f\" viewBox=\"0 0 %.0f %.0f\">\n<rect width=\"100%%\" "
             "height=\"100%%\" fill=\"white\"/>\n",
             width_, height_, width_, height_) +
         body_ + "</svg>\n";
}

std::string Svg::Colour(size_t i) {
  static const char* kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                   "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                                   "#bcbd22", "#17becf", "#393b79", "#637939"};
  return kColours[i % (sizeof(kColours) / sizeof(kColours[0]))];
}

}  // namespace wxroute
