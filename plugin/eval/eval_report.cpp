// SPDX-License-Identifier: Apache-2.0
#include "plugin/eval/eval_report.h"

#include "core/util/atomic_file.h"
#include "core/util/error.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>

namespace fs = std::filesystem;

namespace specden {

namespace {

std::string escaped(const std::string& text)
{
    std::string s;
    for (char c : text) {
        switch (c) {
        case '&': s += "&amp;"; break;
        case '<': s += "&lt;"; break;
        case '>': s += "&gt;"; break;
        case '"': s += "&quot;"; break;
        default: s += c;
        }
    }
    return s;
}

/// A name usable as a file name and an HTML id: letters and digits, the rest '-'.
std::string slug(const std::string& text)
{
    std::string s;
    for (char c : text) s += std::isalnum(static_cast<unsigned char>(c)) ? char(std::tolower(c)) : '-';
    return s;
}

struct Crop {
    int x = 0, y = 0, size = 0;
};

/// Mean absolute error of display RGB per pixel.
std::vector<float> error_map(const std::vector<float>& a, const std::vector<float>& ref)
{
    std::vector<float> e(a.size() / 3);
    for (size_t i = 0; i < e.size(); ++i)
        e[i] = (std::abs(a[3 * i] - ref[3 * i]) + std::abs(a[3 * i + 1] - ref[3 * i + 1]) +
                std::abs(a[3 * i + 2] - ref[3 * i + 2])) /
               3.f;
    return e;
}

/// The square window (of at most crop_px) with the largest summed error: where the
/// output is worst is where a reader should look first.
Crop worst_window(const std::vector<float>& error, int w, int h, int size)
{
    Crop c{0, 0, std::min({size, w, h})};
    if (c.size == w && c.size == h) return c;
    std::vector<double> integral(size_t(w + 1) * (h + 1), 0.0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            integral[size_t(y + 1) * (w + 1) + x + 1] = error[size_t(y) * w + x] +
                                                        integral[size_t(y) * (w + 1) + x + 1] +
                                                        integral[size_t(y + 1) * (w + 1) + x] -
                                                        integral[size_t(y) * (w + 1) + x];
    double best = -1;
    const int step = std::max(1, c.size / 16);
    for (int y = 0; y + c.size <= h; y += step)
        for (int x = 0; x + c.size <= w; x += step) {
            const int x1 = x + c.size, y1 = y + c.size;
            const double sum = integral[size_t(y1) * (w + 1) + x1] - integral[size_t(y) * (w + 1) + x1] -
                               integral[size_t(y1) * (w + 1) + x] + integral[size_t(y) * (w + 1) + x];
            if (sum > best) best = sum, c.x = x, c.y = y;
        }
    return c;
}

/// A perceptually ordered ramp (black, purple, red, orange, pale yellow) for t in 0..1.
std::array<float, 3> heat_colour(float t)
{
    static const float stops[5][3] = {
        {0, 0, 0}, {87, 16, 110}, {188, 55, 84}, {249, 142, 9}, {252, 255, 164}};
    t = std::clamp(t, 0.f, 1.f) * 4.f;
    const int i = std::min(3, int(t));
    const float f = t - float(i);
    return {stops[i][0] + f * (stops[i + 1][0] - stops[i][0]), stops[i][1] + f * (stops[i + 1][1] - stops[i][1]),
            stops[i][2] + f * (stops[i + 1][2] - stops[i][2])};
}

/// Writes the crop of a packed 0..255 image (channels 3, or 1 mapped to heat) as a
/// PNG, through a temporary file renamed into place.
void write_png(const std::string& path, const std::vector<float>& pixels, int channels, int w, const Crop& c)
{
    OIIO::ImageSpec spec(c.size, c.size, 3, OIIO::TypeDesc::UINT8);
    std::vector<unsigned char> bytes(size_t(c.size) * c.size * 3);
    for (int y = 0; y < c.size; ++y)
        for (int x = 0; x < c.size; ++x) {
            const float* p = &pixels[(size_t(c.y + y) * w + c.x + x) * channels];
            std::array<float, 3> rgb =
                channels == 3 ? std::array<float, 3>{p[0], p[1], p[2]} : heat_colour(p[0] / EvalReport::heat_full_scale);
            for (int k = 0; k < 3; ++k)
                bytes[(size_t(y) * c.size + x) * 3 + k] = (unsigned char)std::lround(std::clamp(rgb[k], 0.f, 255.f));
        }
    OIIO::ImageBuf buf(spec, bytes.data());
    const fs::path target(path);
    const std::string temporary = (target.parent_path() / ("." + target.stem().string() + ".tmp.png")).string();
    if (!buf.write(temporary)) SPECDEN_ERROR(path, ": ", buf.geterror());
    std::error_code ec;
    fs::rename(temporary, path, ec);
    if (ec) SPECDEN_ERROR(path, ": ", ec.message());
}

}  // namespace

std::string html_from_markdown(const std::string& md)
{
    std::string html;
    bool in_table = false, header = false;
    for (auto line_view : OIIO::Strutil::splits(md, "\n")) {
        const std::string line(OIIO::Strutil::strip(line_view));
        if (!line.empty() && line[0] == '|') {
            auto cells = OIIO::Strutil::splits(line.substr(1, line.size() - (line.back() == '|' ? 2 : 1)), "|");
            const bool separator = std::all_of(line.begin(), line.end(), [](char c) {
                return c == '|' || c == '-' || c == ':' || c == ' ';
            });
            if (separator) continue;
            if (!in_table) html += "<table>\n", in_table = true, header = true;
            html += "<tr>";
            for (const auto& cell : cells)
                html += (header ? "<th>" : "<td>") + escaped(std::string(OIIO::Strutil::strip(cell))) +
                        (header ? "</th>" : "</td>");
            html += "</tr>\n";
            header = false;
            continue;
        }
        if (in_table) html += "</table>\n", in_table = false;
        if (line.empty()) continue;
        size_t level = 0;
        while (level < line.size() && line[level] == '#') ++level;
        if (level > 0 && level <= 4)
            html += "<h" + std::to_string(level + 1) + ">" + escaped(std::string(OIIO::Strutil::strip(line.substr(level)))) +
                    "</h" + std::to_string(level + 1) + ">\n";
        else
            html += "<p>" + escaped(line) + "</p>\n";
    }
    if (in_table) html += "</table>\n";
    return html;
}

EvalReport::EvalReport(const std::string& dir) : m_dir(dir)
{
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) SPECDEN_ERROR(dir, ": cannot make the report folder: ", ec.message());
}

void EvalReport::add(const std::string& title, const EvalPictures& pictures, const std::string& crop_by)
{
    const auto& images = pictures.images;
    auto find = [&](const std::string& name) {
        return std::find_if(images.begin(), images.end(), [&](const auto& i) { return i.first == name; });
    };
    const auto ref = find("reference");
    if (ref == images.end()) SPECDEN_ERROR(title, ": no reference among the pictures");
    auto chooser = find(crop_by);
    if (chooser == images.end()) chooser = images.size() > 1 ? images.begin() + 1 : images.begin();
    const int w = pictures.width, h = pictures.height;
    const Crop crop = worst_window(error_map(chooser->second, ref->second), w, h, crop_px);

    const std::string id = std::to_string(++m_cases) + "-" + slug(title);
    const std::string folder = m_dir + "/" + id;
    fs::create_directories(folder);
    std::string figures, overlays;
    // Shown at 1:1 in the row; the zoom shows 4:1 (or 1:1 again).
    const std::string one = " width=\"" + std::to_string(crop.size) + "\"",
                      four = " width=\"" + std::to_string(4 * crop.size) + "\"";
    for (const auto& [name, pixels] : images) {
        const std::string file = slug(name) + ".png", fig_id = id + "-" + slug(name);
        write_png(folder + "/" + file, pixels, 3, w, crop);
        const std::string src = id + "/" + file;
        std::string heat;
        // Every image but the reference and the albedo gets its error against the reference.
        if (name != "reference" && name != "albedo") {
            const std::string heat_file = slug(name) + "-error.png";
            write_png(folder + "/" + heat_file, error_map(pixels, ref->second), 1, w, crop);
            heat = "<a href=\"#z-" + fig_id + "-error\"><img" + one + " src=\"" + id + "/" + heat_file +
                   "\" alt=\"error of " + escaped(name) + "\"></a>";
            overlays += "<div class=\"zoom\" id=\"z-" + fig_id + "-error\"><p>" + escaped(title) + ": error of " +
                        escaped(name) + " at 4:1 · <a href=\"#\">close</a></p><img" + four + " src=\"" + id + "/" +
                        heat_file + "\" alt=\"\"></div>\n";
        }
        figures += "<figure><a href=\"#z-" + fig_id + "\"><img" + one + " src=\"" + src + "\" alt=\"" + escaped(name) +
                   "\"></a>" + heat + "<figcaption>" + escaped(name) + "</figcaption></figure>\n";

        overlays += "<div class=\"zoom\" id=\"z-" + fig_id + "\"><p>" + escaped(title) + ": " + escaped(name) +
                    " at 4:1 · <a href=\"#z1-" + fig_id + "\">1:1</a> · <a href=\"#\">close</a></p><img" + four + " src=\"" +
                    src + "\" alt=\"\"></div>\n";
        overlays += "<div class=\"zoom\" id=\"z1-" + fig_id + "\"><p>" + escaped(title) + ": " + escaped(name) +
                    " at 1:1 · <a href=\"#z-" + fig_id + "\">4:1</a> · <a href=\"#\">close</a></p><img src=\"" + src +
                    "\" alt=\"\"></div>\n";
    }
    m_sections += "<section><h2>" + escaped(title) + "</h2><p class=\"note\">" + std::to_string(crop.size) + " × " +
                  std::to_string(crop.size) + " px at (" + std::to_string(crop.x) + ", " + std::to_string(crop.y) +
                  ") of " + std::to_string(w) + " × " + std::to_string(h) + ", where " + escaped(chooser->first) +
                  " errs most</p>\n<div class=\"row\">\n" + figures + "</div>\n" + overlays + "</section>\n";
}

void EvalReport::finish(const std::string& table_md)
{
    const std::string page = R"(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>specden eval</title>
<style>
body { font: 14px sans-serif; margin: 1em; background: #fff; color: #111; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #bbb; padding: 2px 6px; text-align: right; }
th:first-child, td:first-child, th:nth-child(2), td:nth-child(2) { text-align: left; }
.row { display: flex; flex-wrap: wrap; gap: 8px; }
figure { margin: 0; }
figure img { display: block; image-rendering: pixelated; }
figcaption { font-size: 12px; max-width: )" + std::to_string(crop_px) + R"(px; }
.note { color: #555; }
.zoom { display: none; position: fixed; inset: 0; background: #222; color: #eee; overflow: auto; padding: 1em; }
.zoom:target { display: block; }
.zoom a { color: #9cf; }
.zoom img { image-rendering: pixelated; }
</style></head><body>
<h1>specden eval</h1>
<p id="status">images loading</p>
<p class="note">Click a picture for 4:1 and 1:1. Under each output, its error against the reference (mean absolute
display error; black 0, pale yellow )" + OIIO::Strutil::fmt::format("{:g}", heat_full_scale) +
                             R"( of 255 or more).</p>
)" + html_from_markdown(table_md) +
                             m_sections + R"(<script>
window.addEventListener("load", function () {
  var images = document.querySelectorAll("img"), loaded = 0;
  images.forEach(function (i) { if (i.complete && i.naturalWidth > 0) loaded++; });
  document.getElementById("status").textContent = "images loaded: " + loaded + " of " + images.length;
});
</script>
</body></html>
)";
    core::write_file_atomically(m_dir + "/index.html", page);
}

}  // namespace specden
