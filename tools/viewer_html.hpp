// The self-contained browser viewer of a plan (`regrasp replay PLAN.json --html OUT.html`).
//
// The page is the template tools/viewer/viewer.html (embedded at build time) with the plan
// (FORMATS.md "Plan file") inlined as JSON: inline JS and CSS, no network, no external fonts. It
// draws the hand, the object at its pose, contact forces and friction cones, the free fingers'
// transit paths, a timeline scrubber with play/pause and speed, and mu_T(t) with the regrasp
// events. Planar plans are drawn in the plane; spatial plans in an orthographic projection onto
// the xz, xy or yz plane (selectable), without hidden-line removal.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace regrasp {

// `plan` must be a valid plan document (validate with io::plan_from_json first).
std::string render_viewer_html(const nlohmann::json& plan);

}  // namespace regrasp
