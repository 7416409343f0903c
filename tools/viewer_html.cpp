#include "tools/viewer_html.hpp"

#include "core/io/atomic_write.hpp"
#include "tools/viewer/viewer_template.hpp"

#include <stdexcept>

namespace regrasp {

namespace {
constexpr const char* kPlaceholder = "@REGRASP_PLAN_JSON@";
}

std::string render_viewer_html(const nlohmann::json& plan) {
  std::string page = viewer::kViewerTemplate;
  const auto at = page.find(kPlaceholder);
  if (at == std::string::npos || page.find(kPlaceholder, at + 1) != std::string::npos)
    throw std::logic_error("viewer template: expected exactly one plan placeholder");
  io::check_finite(plan);  // FORMATS.md: no NaN or infinity in a plan, in any output
  // Inside <script type="application/json"> the text must not contain "</script" or "<!--";
  // JSON has '<' only inside strings, where "\u003c" is an equivalent escape.
  const std::string json = plan.dump(-1, ' ', false, nlohmann::json::error_handler_t::strict);
  std::string safe;
  safe.reserve(json.size() + 64);
  for (char c : json) {
    if (c == '<')
      safe += "\\u003c";
    else
      safe += c;
  }
  page.replace(at, std::string(kPlaceholder).size(), safe);
  return page;
}

}  // namespace regrasp
