#include "tools/figures.hpp"

#include "core/constants.hpp"
#include "core/io/atomic_write.hpp"
#include "core/io/scene_io.hpp"
#include "core/kinematics.hpp"
#include "core/shape.hpp"
#include "planner/task_io.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace regrasp {
namespace {

namespace fs = std::filesystem;

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string fmt(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// A temporary working directory, removed at scope exit.
struct WorkDir {
  fs::path path;
  WorkDir() {
    std::random_device rd;
    path = fs::temp_directory_path() / ("regrasp-figures-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
    fs::create_directories(path);
  }
  ~WorkDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// Grey level of instant i of n, light (early) to black (late), as a gnuplot colour.
std::string shade(int i, int n) {
  const double g = n <= 1 ? 0.0 : 0.72 * (1.0 - static_cast<double>(i) / (n - 1));
  const int v = static_cast<int>(std::lround(255.0 * g));
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", v, v, v);
  return buf;
}

// Outline of the planar object in O (closed polyline; a curved boundary as 72 chords). A shape
// that looks the same however it is turned (the circle) also gets the radius from O to its s = 0
// point, so that the rotation shows.
std::vector<Vec2> outline_O(const ShapeSpec& spec) {
  const PlanarShape shape(spec);
  std::vector<Vec2> pts = shape.outline(72);
  if (shape.rotationally_symmetric()) {
    pts.emplace_back(0.0, 0.0);
    pts.push_back(shape.eval(0.0).p);
  }
  return pts;
}

// Samples drawn in the strobe: the start, the sample at (or just after) each event, the end; with
// no events five instants evenly in time.
std::vector<int> strobe_samples(const Plan& plan) {
  std::vector<int> idx;
  const int ns = static_cast<int>(plan.samples.size());
  if (ns == 0) return idx;
  idx.push_back(0);
  if (plan.events.empty()) {
    for (int k = 1; k < 4; ++k) idx.push_back(k * (ns - 1) / 4);
  }
  for (const PlanEvent& ev : plan.events) {
    int best = ns - 1;
    for (int s = 0; s < ns; ++s)
      if (plan.samples[s].t >= ev.t - 1e-9) {
        best = s;
        break;
      }
    idx.push_back(best);
  }
  idx.push_back(ns - 1);
  std::sort(idx.begin(), idx.end());
  idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
  return idx;
}

// Rotation of a sample from the start, in the motion's direction (deg).
double sample_phi_deg(const Plan& plan, const Task& task, int s) {
  const double sign = task.motion.rotate >= 0.0 ? 1.0 : -1.0;
  return sign * (plan.samples[s].pose.phi - task.motion.start.phi) * 180.0 / kPi;
}

std::string terminals(const std::string& base, int w, int h) {
  std::ostringstream o;
  o << "set terminal pngcairo size " << w << "," << h << " enhanced font 'DejaVu Sans,12' linewidth 1.2\n"
    << "set output '" << base << ".png'\nreplot_me\n"
    << "set terminal svg size " << w << "," << h << " dynamic enhanced font 'DejaVu Sans,12' linewidth 1.2 background '#ffffff'\n"
    << "set output '" << base << ".svg'\nreplot_me\nset output\n";
  return o.str();
}

// Fig. 8(a): the hand and the object at several instants; at each switch the regrasping finger
// dashed.
std::string strobe_script(const Plan& plan, const Task& task) {
  const Scene& scene = task.scene;
  const std::vector<int> idx = strobe_samples(plan);
  const int n = static_cast<int>(idx.size());
  const std::vector<Vec2> outline = outline_O(scene.object.shape);
  std::map<std::string, int> finger_of;
  for (std::size_t i = 0; i < scene.fingers.size(); ++i) finger_of[scene.fingers[i].name] = static_cast<int>(i);
  std::vector<int> offset(scene.fingers.size() + 1, 0);
  for (std::size_t i = 0; i < scene.fingers.size(); ++i) offset[i + 1] = offset[i] + scene.fingers[i].dofs();

  std::ostringstream d, plot;
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  const auto grow = [&](const Vec3& p) {
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  };
  plot << "plot ";
  bool first = true;
  const auto add = [&](const std::string& item) {
    plot << (first ? "" : ", \\\n     ") << item;
    first = false;
  };
  bool dashed_key = false;
  for (int j = 0; j < n; ++j) {
    const PlanSample& s = plan.samples[idx[j]];
    const Pose pose = Pose::planar(s.pose.position.x(), s.pose.position.y(), s.pose.phi);
    // Which finger regrasps at this instant (if it is a switch).
    std::string regrasp;
    for (const PlanEvent& ev : plan.events)
      if (std::abs(ev.t - s.t) <= 1.0 / std::max(plan.summary.sample_rate.value_or(100.0), 1.0) + 1e-9 &&
          s.t >= ev.t - 1e-9)
        regrasp = ev.regrasp;
    d << "$obj" << j << " << EOD\n";
    for (const Vec2& p : outline) {
      const Vec3 u = pose.position + pose.R * Vec3(p.x(), p.y(), 0.0);
      grow(u);
      d << fmt(u.x()) << " " << fmt(u.y()) << "\n";
    }
    d << "EOD\n$hand" << j << " << EOD\n";
    std::ostringstream dash;
    for (std::size_t fi = 0; fi < scene.fingers.size(); ++fi) {
      const Finger& f = scene.fingers[fi];
      FingerVec q = FingerVec::Zero();
      q.head(f.dofs()) = s.q.segment(offset[fi], f.dofs());
      FingerKinematics fk;
      forward_kinematics(f, q, fk);
      std::ostringstream& out = f.name == regrasp ? dash : d;
      for (int l = 0; l < f.dofs(); ++l) {
        grow(fk.joint_origin[l]);
        out << fmt(fk.joint_origin[l].x()) << " " << fmt(fk.joint_origin[l].y()) << "\n";
      }
      grow(fk.tip);
      out << fmt(fk.tip.x()) << " " << fmt(fk.tip.y()) << "\n\n";
    }
    d << "EOD\n";
    const std::string c = shade(j, n);
    char label[96];
    std::snprintf(label, sizeof label, "{/Symbol f} = %.0f deg%s", sample_phi_deg(plan, task, idx[j]),
                  regrasp.empty() ? "" : (", " + regrasp + " regrasps").c_str());
    add("$obj" + std::to_string(j) + " with lines lw 2.5 lc rgb '" + c + "' title '" + label + "'");
    add("$hand" + std::to_string(j) + " with linespoints lw 1.8 pt 7 ps 0.6 lc rgb '" + c + "' notitle");
    if (!regrasp.empty()) {
      d << "$dash" << j << " << EOD\n" << dash.str() << "EOD\n";
      add("$dash" + std::to_string(j) + " with linespoints dt (8,6) lw 2.2 pt 6 ps 0.8 lc rgb '#c0392b' " +
          (dashed_key ? std::string("notitle") : std::string("title 'regrasping finger at the switch'")));
      dashed_key = true;
    }
  }
  // Finger bases.
  d << "$bases << EOD\n";
  for (const Finger& f : scene.fingers) d << fmt(f.base_position.x()) << " " << fmt(f.base_position.y()) << "\n";
  d << "EOD\n";
  add("$bases with points pt 5 ps 1.4 lc rgb '#000000' title 'finger bases'");
  const double pad = 0.08 * std::max(xmax - xmin, ymax - ymin);
  std::ostringstream s;
  s << d.str() << "set size ratio -1\nset grid lc rgb '#dddddd'\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n"
    << "set xrange [" << fmt(xmin - pad) << ":" << fmt(xmax + pad) << "]\n"
    << "set yrange [" << fmt(ymin - pad) << ":" << fmt(ymax + pad) << "]\n"
    << "set key outside right top vertical Left reverse spacing 1.3\n"
    << "set title 'Twirl: hand and object at the start, each switch and the end'\n";
  // Canvas height from the data's aspect ratio (equal axes): about 650 px of plot width beside
  // the key, plus room for the title and the axis labels.
  const double aspect = (ymax - ymin + 2 * pad) / std::max(xmax - xmin + 2 * pad, 1e-9);
  const int height = std::clamp(static_cast<int>(std::lround(650.0 * aspect + 120.0)), 420, 1400);
  std::string t = terminals("strobe", 1150, height);
  const std::string p = plot.str() + "\n";
  for (std::size_t pos; (pos = t.find("replot_me")) != std::string::npos;) t.replace(pos, 9, p);
  return s.str() + t;
}

// Fig. 8(b): mu_T against phi with the switches marked; the curve is broken at each switch and
// ends there at mu_T_before / starts at mu_T_after (the left and right limits). A plan with a
// mu_T band gets it shaded about the curve.
std::string mu_script(const Plan& plan, const Task& task) {
  std::ostringstream d, s;
  d << "$mu << EOD\n";
  std::size_t e = 0;
  double ymax = 0.0;
  for (std::size_t k = 0; k < plan.samples.size(); ++k) {
    const PlanSample& smp = plan.samples[k];
    while (e < plan.events.size() && smp.t >= plan.events[e].t - 1e-12) {
      const PlanEvent& ev = plan.events[e];
      d << fmt(ev.phi_deg) << " " << fmt(ev.mu_T_before) << "\n\n" << fmt(ev.phi_deg) << " " << fmt(ev.mu_T_after) << "\n";
      ymax = std::max({ymax, ev.mu_T_before, ev.mu_T_after});
      ++e;
    }
    d << fmt(sample_phi_deg(plan, task, static_cast<int>(k))) << " " << fmt(smp.mu_T) << "\n";
    ymax = std::max(ymax, smp.mu_T);
  }
  d << "EOD\n";
  // The mu_T band (samples[].mu_T_band, planner/mu_band.hpp): phi lo hi for the samples that
  // carry one (gnuplot's filledcurves joins them linearly when only every n-th sample has one),
  // one block per phase so that the band breaks at the switches like the curve.
  const bool band = plan.summary.mu_T_band.has_value();
  if (band) {
    d << "$band << EOD\n";
    std::size_t ph = 0;
    for (std::size_t k = 0; k < plan.samples.size(); ++k) {
      const PlanSample& smp = plan.samples[k];
      const std::size_t now = static_cast<std::size_t>(phase_at(plan.phases, smp.t, 0.0, /*clamp=*/true));
      if (now != ph) d << "\n";
      ph = now;
      if (!smp.mu_T_band) continue;
      d << fmt(sample_phi_deg(plan, task, static_cast<int>(k))) << " " << fmt((*smp.mu_T_band)[0]) << " "
        << fmt((*smp.mu_T_band)[1]) << "\n";
      ymax = std::max(ymax, (*smp.mu_T_band)[1]);
    }
    d << "EOD\n";
  }
  d << "$limits << EOD\n";
  for (const PlanEvent& ev : plan.events)
    d << fmt(ev.phi_deg) << " " << fmt(ev.mu_T_before) << "\n" << fmt(ev.phi_deg) << " " << fmt(ev.mu_T_after) << "\n";
  if (plan.events.empty()) d << "NaN NaN\n";
  d << "EOD\n";
  const double top = ymax > 0.0 ? 1.18 * ymax : 1.0;
  s << d.str() << "set grid lc rgb '#dddddd'\nset xlabel '{/Symbol f} (deg)'\nset ylabel '{/Symbol m}_T'\n"
    << "set xrange [0:" << fmt(std::abs(task.motion.rotate) * 180.0 / kPi) << "]\nset yrange [0:" << fmt(top) << "]\n"
    << "set key outside right top vertical Left reverse spacing 1.3\nset title 'Task-oriented measure during the twirl'\n";
  int tag = 1;
  for (const PlanEvent& ev : plan.events) {
    s << "set arrow " << tag << " from " << fmt(ev.phi_deg) << ", graph 0 to " << fmt(ev.phi_deg)
      << ", graph 1 nohead dt (6,4) lw 1.5 lc rgb '#c0392b'\n";
    s << "set label " << tag << " '" << ev.release << " {/Symbol \\256} " << ev.regrasp << "' at " << fmt(ev.phi_deg)
      << ", graph 0.96 offset 0.5,0 left tc rgb '#c0392b' font ',11'\n";
    ++tag;
  }
  std::string t = terminals("mu_T", 1100, 560);
  std::string band_plot;
  if (band) {
    char title[160];
    std::snprintf(title, sizeof title, "band: contacts +-%.3g mm", 1000.0 * plan.summary.mu_T_band->delta);
    band_plot = std::string("$band using 1:2:3 with filledcurves fc rgb '#1f4e9c' fs transparent solid 0.22 noborder title '") +
                title + "', ";
  }
  const std::string p =
      "plot " + band_plot + "$mu with lines lw 2.2 lc rgb '#1f4e9c' title '{/Symbol m}_T', "
      "$limits with points pt 7 ps 0.9 lc rgb '#1f4e9c' title 'just before / after a regrasp', "
      "NaN with lines dt (6,4) lw 1.5 lc rgb '#c0392b' title 'regrasp (switch)'\n";
  for (std::size_t pos; (pos = t.find("replot_me")) != std::string::npos;) t.replace(pos, 9, p);
  return s.str() + t;
}

// Fig. 7 style: one row per finger over phi, a bar while it holds the object (labelled with the
// phase's grasp), a thin line while it is in transit, the switches marked.
std::string schedule_script(const Plan& plan, const Task& task) {
  std::ostringstream d, s;
  const int nf = static_cast<int>(task.scene.fingers.size());
  auto row = [&](const std::string& name) {
    for (int f = 0; f < nf; ++f)
      if (task.scene.fingers[static_cast<std::size_t>(f)].name == name) return nf - f;
    return 0;
  };
  d << "$hold << EOD\n";
  for (const PlanPhase& ph : plan.phases) {
    const double a = sample_phi_deg(plan, task, 0) + 0.0, from = [&] {
      for (const PlanEvent& e : plan.events)
        if (std::abs(e.t - ph.t_start) < 1e-9) return e.phi_deg;
      return a;
    }();
    double to = std::abs(task.motion.rotate) * 180.0 / kPi;
    for (const PlanEvent& e : plan.events)
      if (std::abs(e.t - ph.t_end) < 1e-9) to = e.phi_deg;
    for (const std::string& f : ph.fingers) d << fmt(from) << " " << fmt(to) << " " << row(f) << "\n";
  }
  d << "EOD\n$transit << EOD\n";
  for (int f = 0; f < nf; ++f) {
    const std::string& name = task.scene.fingers[static_cast<std::size_t>(f)].name;
    bool open = false;
    for (std::size_t k = 0; k < plan.samples.size(); ++k) {
      const auto& tr = plan.samples[k].transit;
      const bool moving = tr && std::find(tr->begin(), tr->end(), name) != tr->end();
      if (moving) {
        d << fmt(sample_phi_deg(plan, task, static_cast<int>(k))) << " " << row(name) << "\n";
        open = true;
      } else if (open) {
        d << "\n";
        open = false;
      }
    }
    if (open) d << "\n";
  }
  d << "NaN NaN\nEOD\n";
  s << d.str() << "set xlabel '{/Symbol f} (deg)'\nset yrange [0.3:" << nf + 0.7 << "]\n"
    << "set xrange [0:" << fmt(std::abs(task.motion.rotate) * 180.0 / kPi) << "]\nset ytics (";
  for (int f = 0; f < nf; ++f)
    s << (f ? ", " : "") << "'" << task.scene.fingers[static_cast<std::size_t>(f)].name << "' " << nf - f;
  s << ")\nset grid xtics lc rgb '#dddddd'\nset key outside bottom center horizontal\n"
    << "set title 'Switching sequence of the regrasps'\n";
  int tag = 1;
  for (const PlanEvent& ev : plan.events) {
    s << "set arrow " << tag << " from " << fmt(ev.phi_deg) << ", graph 0 to " << fmt(ev.phi_deg)
      << ", graph 1 nohead dt (6,4) lw 1.5 lc rgb '#c0392b'\n";
    s << "set label " << tag << " '" << fmt(ev.phi_deg) << "' at " << fmt(ev.phi_deg)
      << ", graph 1 offset 0,0.6 center tc rgb '#c0392b' font ',10'\n";
    ++tag;
  }
  std::string t = terminals("schedule", 900, 320);
  const std::string p =
      "plot $hold using 1:3:2:1:($3-0.28):($3+0.28) with boxxyerror fs solid 0.85 lc rgb '#1f4e9c' title 'holds the object', "
      "$transit using 1:2 with lines lw 2 dt (2,2) lc rgb '#7f8c8d' title 'in transit', "
      "NaN with lines dt (6,4) lw 1.5 lc rgb '#c0392b' title 'switch'\n";
  for (std::size_t pos; (pos = t.find("replot_me")) != std::string::npos;) t.replace(pos, 9, p);
  return s.str() + t;
}

void run_gnuplot(const WorkDir& w, const std::string& script) {
  const char* env = std::getenv("REGRASP_GNUPLOT");
  const std::string gp = env && *env ? env : "gnuplot";
  const std::string cmd = "cd " + quote(w.path.string()) + " && " + gp + " " + quote(script) + " > " +
                          quote(script + ".log") + " 2>&1 < /dev/null";
  const int status = std::system(cmd.c_str());
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code != 0) {
    std::string log = slurp(w.path / (script + ".log"));
    std::replace(log.begin(), log.end(), '\n', ' ');
    if (log.size() > 300) log = log.substr(0, 300) + "...";
    throw FigureError(gp + " failed on " + script + " (exit " + std::to_string(code) +
                      "; install gnuplot-nox, tools/setup does): " + log);
  }
}

// Histogram data block with logarithmic bins over [lo, hi] (values below lo count in the first):
// geometric bin centre, count, bin edges; `scale` converts the values to the axis unit. The errors
// of a trial that drops the object are metres where a held one's are millimetres.
std::string histogram(const std::string& name, const std::vector<double>& values, double scale, double lo, double hi,
                      int bins) {
  std::vector<int> count(static_cast<std::size_t>(bins), 0);
  const double w = std::log(hi / lo) / bins;
  for (double v : values) {
    const double x = std::max(v * scale, lo);
    const int b = std::clamp(static_cast<int>(std::floor(std::log(x / lo) / w)), 0, bins - 1);
    ++count[static_cast<std::size_t>(b)];
  }
  std::ostringstream d;
  d << "$" << name << " << EOD\n";
  for (int b = 0; b < bins; ++b)
    d << fmt(lo * std::exp((b + 0.5) * w)) << " " << count[static_cast<std::size_t>(b)] << " " << fmt(lo * std::exp(b * w))
      << " " << fmt(lo * std::exp((b + 1) * w)) << "\n";
  d << "EOD\n";
  return d.str();
}

// gnuplot's enhanced text reads _ as a subscript.
std::string escape_enhanced(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '_' ? std::string("\\_") : std::string(1, c);
  return out;
}

// Histograms of the final errors (top) and the worst trials' error traces (bottom).
std::string trials_script(const planner::TrialsReport& r, const std::vector<std::pair<std::string, std::string>>& outputs) {
  const double to_deg = 180.0 / kPi;
  std::vector<double> pos, ang;
  for (const planner::TrialResult& t : r.trials)
    if (t.error.empty()) {
      pos.push_back(t.final_position_error);
      ang.push_back(t.final_angle_error);
    }
  const int bins = std::clamp(static_cast<int>(std::lround(std::sqrt(static_cast<double>(pos.size())))) * 2, 5, 40);
  const double pos_tol = r.nominal.position_tolerance * 1e3, ang_tol = r.nominal.angle_tolerance * to_deg;
  // From a thousandth of the tolerance (smaller errors count in the first bin) to the largest.
  const double pos_lo = 1e-3 * pos_tol, ang_lo = 1e-3 * ang_tol;
  const double pos_hi = 1.5 * std::max(2.0 * pos_tol, pos.empty() ? 0.0 : *std::max_element(pos.begin(), pos.end()) * 1e3);
  const double ang_hi = 1.5 * std::max(2.0 * ang_tol, ang.empty() ? 0.0 : *std::max_element(ang.begin(), ang.end()) * to_deg);
  std::ostringstream d, s;
  d << histogram("pos", pos, 1e3, pos_lo, pos_hi, bins) << histogram("ang", ang, to_deg, ang_lo, ang_hi, bins);
  auto trace = [&](const std::string& name, const std::vector<std::pair<double, Vec2>>& pts) {
    d << "$" << name << " << EOD\n";
    for (const auto& p : pts) d << fmt(p.first) << " " << fmt(p.second.x()) << " " << fmt(p.second.y()) << "\n";
    if (pts.empty()) d << "NaN NaN NaN\n";
    d << "EOD\n";
  };
  std::vector<std::pair<double, Vec2>> nominal;
  for (const planner::PhysicsTraceSample& t : r.nominal.trace)
    nominal.emplace_back(t.t, Vec2((t.pose.head<2>() - t.plan_pose.head<2>()).norm() * 1e3, std::abs(t.pose.z() - t.plan_pose.z()) * to_deg));
  trace("nominal", nominal);
  // Zero errors (the start of an unperturbed run) are left out of the logarithmic axis.
  std::string pos_plot = "plot " + fmt(pos_tol) + " with lines dt (6,4) lw 1.5 lc rgb '#c0392b' title 'final tolerance', "
                         "$nominal using 1:($2 > 0 ? $2 : NaN) with lines lw 3 lc rgb '#999999' title 'nominal'",
              ang_plot = "plot " + fmt(ang_tol) + " with lines dt (6,4) lw 1.5 lc rgb '#c0392b' title 'final tolerance', "
                         "$nominal using 1:($3 > 0 ? $3 : NaN) with lines lw 3 lc rgb '#999999' title 'nominal'";
  const char* colours[] = {"#c0392b", "#d35400", "#8e44ad", "#1f4e9c", "#16a085", "#2c3e50", "#7f8c8d", "#27ae60"};
  for (std::size_t w = 0; w < r.worst.size(); ++w) {
    const planner::TrialResult& t = r.trials[static_cast<std::size_t>(r.worst[w])];
    std::vector<std::pair<double, Vec2>> pts;
    for (const planner::TrialTracePoint& p : t.trace) pts.emplace_back(p.t, Vec2(p.position_error * 1e3, p.angle_error * to_deg));
    const std::string name = "trial" + std::to_string(t.index);
    trace(name, pts);
    const std::string style = " with lines lw 1.6 lc rgb '" + std::string(colours[w % 8]) + "' title 'trial " +
                              std::to_string(t.index) + (t.ok ? "" : " (fails)") + "'";
    pos_plot += ", $" + name + " using 1:($2 > 0 ? $2 : NaN)" + style;
    ang_plot += ", $" + name + " using 1:($3 > 0 ? $3 : NaN)" + style;
  }
  char title[200];
  std::snprintf(title, sizeof title, "%d trials, %d passed (%.1f %%), perturb %s", r.options.trials, r.passed,
                100.0 * r.success_rate, escape_enhanced(planner::format_perturbation_ranges(r.options.ranges)).c_str());
  s << d.str();
  for (const auto& [terminal, file] : outputs) {
    s << terminal << "\nset output '" << file << "'\n"
      << "set multiplot layout 2,2 title '" << title << "' font ',11'\nset grid lc rgb '#dddddd'\n"
      << "set key top left font ',9'\nset style fill solid 0.7 border lc rgb '#1f4e9c'\nset yrange [0:*]\n"
      << "set logscale x\nset format x '10^{%L}'\nset offsets 0, 0, graph 0.1, 0\n"
      << "set xrange [" << fmt(pos_lo) << ":" << fmt(pos_hi) << "]\nset xlabel 'final position error (mm)'\nset ylabel 'trials'\n"
      << "set arrow 1 from " << fmt(pos_tol) << ", graph 0 to " << fmt(pos_tol)
      << ", graph 1 nohead dt (6,4) lw 1.5 lc rgb '#c0392b'\n"
      << "plot $pos using 1:2:3:4:(0):2 with boxxyerror lc rgb '#1f4e9c' title 'trials', NaN with lines dt (6,4) lw 1.5 lc rgb '#c0392b' title 'tolerance'\n"
      << "set xrange [" << fmt(ang_lo) << ":" << fmt(ang_hi) << "]\nset xlabel 'final angle error (deg)'\n"
      << "set arrow 1 from " << fmt(ang_tol) << ", graph 0 to " << fmt(ang_tol)
      << ", graph 1 nohead dt (6,4) lw 1.5 lc rgb '#c0392b'\n"
      << "plot $ang using 1:2:3:4:(0):2 with boxxyerror lc rgb '#1f4e9c' title 'trials', NaN with lines dt (6,4) lw 1.5 lc rgb '#c0392b' title 'tolerance'\n"
      << "unset arrow 1\nset offsets 0, 0, 0, 0\nunset logscale x\nset format x '%g'\nset xrange [*:*]\nset logscale y\nset format y '10^{%L}'\n"
      << "set yrange [" << fmt(pos_lo) << ":*]\nset xlabel 't (s)'\nset ylabel 'position error (mm)'\n"
      << pos_plot << "\nset yrange [" << fmt(ang_lo) << ":*]\nset ylabel 'angle error (deg)'\n" << ang_plot
      << "\nunset multiplot\nunset logscale y\nset format y '%g'\nset output\n";
  }
  return s.str();
}

}  // namespace

std::vector<std::string> write_trials_figure(const planner::TrialsReport& report, const std::string& out) {
  const std::string png = "set terminal pngcairo size 1200,850 enhanced font 'DejaVu Sans,11' linewidth 1.2";
  const std::string svg = "set terminal svg size 1200,850 dynamic enhanced font 'DejaVu Sans,11' linewidth 1.2 background '#ffffff'";
  const std::string ext = fs::path(out).extension().string();
  std::vector<std::pair<std::string, std::string>> outputs;  // terminal, file in the work directory
  std::vector<std::string> names;
  if (ext == ".png" || ext == ".svg") {
    outputs.emplace_back(ext == ".png" ? png : svg, "trials" + ext);
    names.push_back(out);
  } else {
    outputs = {{png, "trials.png"}, {svg, "trials.svg"}};
    names = {(fs::path(out) / "trials.png").string(), (fs::path(out) / "trials.svg").string()};
  }
  WorkDir w;
  std::ofstream(w.path / "trials.gp") << trials_script(report, outputs);
  run_gnuplot(w, "trials.gp");
  if (names.size() == 2) {
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw io::OutputError(out + ": cannot create the figure directory: " + ec.message());
  }
  std::vector<std::pair<std::string, std::string>> files;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string contents = slurp(w.path / outputs[i].second);
    if (contents.empty()) throw FigureError("gnuplot wrote no " + outputs[i].second);
    files.emplace_back(names[i], contents);
  }
  io::write_files_atomic(files);
  return names;
}

std::vector<std::string> write_plan_figures(const Plan& plan, const std::string& dir) {
  if (plan.dimension != 2) throw FigureError("the strobe and mu_T(phi) figures are drawn for planar plans only");
  if (plan.samples.empty()) throw FigureError("the plan has no samples");
  const Task task = io::parse_embedded_task(plan.task);
  WorkDir w;
  {
    std::ofstream(w.path / "strobe.gp") << strobe_script(plan, task);
    std::ofstream(w.path / "mu_T.gp") << mu_script(plan, task);
    std::ofstream(w.path / "schedule.gp") << schedule_script(plan, task);
  }
  run_gnuplot(w, "strobe.gp");
  run_gnuplot(w, "mu_T.gp");
  run_gnuplot(w, "schedule.gp");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw io::OutputError(dir + ": cannot create the figure directory: " + ec.message());
  std::vector<std::pair<std::string, std::string>> files;
  std::vector<std::string> names;
  for (const char* f : {"strobe.png", "strobe.svg", "mu_T.png", "mu_T.svg", "schedule.png", "schedule.svg"}) {
    const std::string contents = slurp(w.path / f);
    if (contents.empty()) throw FigureError(std::string("gnuplot wrote no ") + f);
    names.push_back((fs::path(dir) / f).string());
    files.emplace_back(names.back(), contents);
  }
  io::write_files_atomic(files);
  return names;
}

}  // namespace regrasp
