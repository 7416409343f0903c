// regrasp map FILE.json --out DIR: the peg-in-hole study of paper Fig. 5. Sweeps the symmetric
// pinch over fingertip height y_t and contact height y_c (planner/map_sweep.hpp; the sweep's
// ranges come from the file's "map" block, planner/optimizer_io.hpp) and writes
//   DIR/map.csv              y_t,y_c,mu_T,feasible (mu_T empty where not evaluable)
//   DIR/map.png, map.svg     contour map of mu_T with the best feasible cell marked (Fig. 5(a))
//   DIR/grasp.png, grasp.svg the optimal grasp (Fig. 5(b))
//   DIR/map.gp, grasp.gp     the gnuplot scripts (and their .dat inputs), to re-plot by hand
// and prints a JSON summary. Plots need gnuplot (Debian gnuplot-nox, in tools/setup).
#include "core/kinematics.hpp"
#include "planner/map_sweep.hpp"
#include "planner/optimizer_io.hpp"
#include "tools/cli.hpp"
#include "tools/eval_error.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

namespace regrasp::cli {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw Failure(path.string() + ": cannot write");
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

void run_gnuplot(const std::filesystem::path& dir, const std::string& script) {
  const std::string cmd = "cd " + shell_quote(dir.string()) + " && gnuplot " + script + " 2> " + script + ".log";
  if (std::system(cmd.c_str()) != 0) {
    std::ifstream log(dir / (script + ".log"));
    std::string first;
    std::getline(log, first);
    throw Failure((dir / script).string() + ": gnuplot failed (install gnuplot-nox; tools/setup does)" +
                  (first.empty() ? "" : ": " + first));
  }
  std::filesystem::remove(dir / (script + ".log"));
}

// `mu`: how the terminal writes mu_T (enhanced text for PNG; plain UTF-8 for SVG, whose
// enhanced-text tspans some SVG renderers garble).
std::string map_script(const planner::PinchMap& m, const std::string& terminal, const std::string& output,
                       double lo_level, double step, const std::string& mu, double best_yt, double best_yc) {
  std::ostringstream s;
  s << "# Contour map of mu_T over (y_t, y_c), paper Fig. 5(a). Inputs: map_grid.dat, best.dat.\n"
    << "set datafile missing '?'\n"
    << "set contour base\nunset surface\nset view map\n"
    << "set cntrparam levels incremental " << num(lo_level) << ", " << num(step) << ", 1\n"
    << "set table 'contours.dat'\nsplot 'map_grid.dat' using 1:2:3 with lines\nunset table\n"
    << "unset contour\nset surface\n"
    << terminal << "\nset output '" << output << "'\n"
    << "set title 'Task-oriented measure " << mu << " of the symmetric pinch, T = diag(20, 1, 20)'\n"
    << "set xlabel 'fingertip height y_t (m)'\nset ylabel 'contact height y_c on the object (m)'\n"
    << "set cblabel '" << mu << "'\n"
    // The optimum also as a drawn circle: some SVG renderers do not draw gnuplot's point symbols.
    << "set object 1 circle at " << num(best_yt) << "," << num(best_yc)
    << " size char 0.9 front fillstyle solid 1.0 border lc rgb 'white' lw 2 fc rgb 'black'\n"
    << "set xrange [" << num(m.y_t.lo) << ":" << num(m.y_t.hi) << "]\n"
    << "set yrange [" << num(m.y_c.lo) << ":" << num(m.y_c.hi) << "]\n"
    << "set palette defined (0 '#30123b', 0.25 '#4686fb', 0.5 '#1ae4b6', 0.75 '#faba39', 1 '#7a0403')\n"
    << "set key bottom left opaque box\n"
    << "plot 'map_grid.dat' using 1:2:3 with image notitle, \\\n"
    << "     'contours.dat' using 1:2 with lines lc rgb '#202020' lw 0.8 title sprintf('contours every %g', " << num(step) << "), \\\n"
    << "     'best.dat' using 1:2 with points pt 7 ps 2.2 lc rgb 'white' notitle, \\\n"
    << "     'best.dat' using 1:2 with points pt 7 ps 1.5 lc rgb 'black' title 'optimum (max " << mu << ")'\n";
  return s.str();
}

std::string grasp_script(const std::string& terminal, const std::string& output, std::string title,
                         const std::string& mu) {
  const std::size_t at = title.find("MU");
  if (at != std::string::npos) title.replace(at, 2, mu);
  std::ostringstream s;
  s << "# The optimal pinch, paper Fig. 5(b). Input: grasp.dat (index 0 object, 1-2 fingers,\n"
    << "# 3 contacts, 4 mass centre).\n"
    << terminal << "\nset output '" << output << "'\n"
    << "set title '" << title << "'\n"
    << "set size ratio -1\nset xlabel 'x (m)'\nset ylabel 'y (m)'\nset grid\n"
    << "set key top right opaque box\n"
    << "set xrange [-2.2:2.2]\nset yrange [-0.3:3.3]\n"
    << "plot 'grasp.dat' index 0 using 1:2 with filledcurves closed fc rgb '#d8d8d8' title 'object (1 x 2 box)', \\\n"
    << "     'grasp.dat' index 0 using 1:2 with lines lc rgb 'black' lw 1.5 notitle, \\\n"
    << "     'grasp.dat' index 1 using 1:2 with linespoints lc rgb '#1f5fbf' lw 5 pt 7 ps 1.4 title 'left finger', \\\n"
    << "     'grasp.dat' index 2 using 1:2 with linespoints lc rgb '#c0392b' lw 5 pt 7 ps 1.4 title 'right finger', \\\n"
    << "     'grasp.dat' index 3 using 1:2 with points pt 7 ps 1.2 lc rgb 'black' title 'contacts', \\\n"
    << "     'grasp.dat' index 4 using 1:2 with points pt 2 ps 2 lw 2 lc rgb 'black' title 'mass centre', \\\n"
    << "     0 with lines lc rgb '#808080' dt 2 notitle\n";
  return s.str();
}

void setup_map(CLI::App& sub) {
  auto file = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto threads = std::make_shared<int>(0);
  auto count = std::make_shared<int>(0);
  auto no_plot = std::make_shared<bool>(false);
  sub.add_option("FILE", *file, "task file with a \"map\" block (tasks/peg_in_hole.json)")->required();
  sub.add_option("--out", *out, "output directory")->required();
  sub.add_option("--threads", *threads, "worker threads (0: the file's, else hardware concurrency)");
  sub.add_option("--count", *count, "cells per axis (overrides the file)");
  sub.add_flag("--no-plot", *no_plot, "write map.csv only");
  sub.callback([=]() {
    planner::OptimizeFile f = load_or_fail([&] { return planner::read_optimize_file(*file); });
    if (f.scene.dimension != 2 || f.scene.object.shape.type != ShapeType::Box || f.map.left < 0)
      throw Failure(*file + ": the pinch map needs a planar scene, a box object and two contacts");
    if (*threads < 0) throw Failure("--threads: expected a number >= 0");
    if (*threads > 0) f.map.threads = *threads;
    if (*count != 0) {
      if (*count < 2 || *count > 10000) throw Failure("--count: expected 2 to 10000");
      f.map.y_t.count = f.map.y_c.count = *count;
    }
    const planner::PinchMap m = planner::sweep_pinch_map(f.scene, f.map, f.request.pose, f.request.weights,
                                                         f.request.feasibility);
    const std::filesystem::path dir(*out);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw Failure(dir.string() + ": cannot create directory: " + ec.message());

    std::ostringstream csv, grid;
    csv << "y_t,y_c,mu_T,feasible\n";
    int evaluable = 0, feasible = 0;
    double max_mu = 0.0;
    for (int i = 0; i < m.y_t.count; ++i) {
      for (int j = 0; j < m.y_c.count; ++j) {
        const std::size_t c = m.index(i, j);
        csv << num(m.y_t.at(i)) << ',' << num(m.y_c.at(j)) << ',' << (m.evaluable[c] ? num(m.mu_T[c]) : "") << ','
            << int(m.feasible[c]) << '\n';
        // The image needs every cell: a non-evaluable cell (J singular at y_t = l1 + l2) is drawn
        // at mu_T = 0, the limit of mu_T at that singularity.
        grid << num(m.y_t.at(i)) << ' ' << num(m.y_c.at(j)) << ' ' << (m.evaluable[c] ? num(m.mu_T[c]) : "0") << '\n';
        evaluable += m.evaluable[c];
        feasible += m.feasible[c];
        if (m.feasible[c]) max_mu = std::max(max_mu, m.mu_T[c]);
      }
      grid << '\n';
    }
    write_file(dir / "map.csv", csv.str());

    nlohmann::json summary;
    summary["cells"] = m.mu_T.size();
    summary["evaluable"] = evaluable;
    summary["feasible"] = feasible;
    summary["threads"] = m.threads;
    summary["seconds"] = m.seconds;
    summary["csv"] = (dir / "map.csv").string();
    if (m.best >= 0) {
      const int bi = m.best / m.y_c.count, bj = m.best % m.y_c.count;
      const double y_t = m.y_t.at(bi), y_c = m.y_c.at(bj);
      summary["best"] = {{"y_t", y_t}, {"y_c", y_c}, {"mu_T", m.mu_T[static_cast<std::size_t>(m.best)]},
                         {"object_y", y_t - y_c}};
      if (!*no_plot) {
        write_file(dir / "map_grid.dat", grid.str());
        write_file(dir / "best.dat", num(y_t) + " " + num(y_c) + "\n");
        const double step = max_mu > 0.1 ? 0.01 : max_mu / 10.0;
        write_file(dir / "map.gp",
                   map_script(m, "set terminal pngcairo size 1000,760 enhanced font 'Sans,12'", "map.png", step, step,
                              "{/Symbol m}_T", y_t, y_c) +
                       map_script(m, "set terminal svg size 1000,760 dynamic noenhanced font 'Sans,12'", "map.svg", step,
                                  step, "\xce\xbc_T", y_t, y_c));
        // The optimal grasp: object outline, finger chains (base, elbow, tip), contacts, centre.
        std::vector<Contact> contacts;
        Pose pose;
        planner::pinch_grasp(f.scene, f.map, f.request.pose, y_t, y_c, contacts, pose);
        std::ostringstream g;
        const double hw = 0.5 * f.scene.object.shape.size.x(), hh = 0.5 * f.scene.object.shape.size.y();
        const double corners[5][2] = {{-hw, -hh}, {hw, -hh}, {hw, hh}, {-hw, hh}, {-hw, -hh}};
        for (const auto& c : corners) {
          const Vec3 p = pose.position + pose.R * Vec3(c[0], c[1], 0.0);
          g << num(p.x()) << ' ' << num(p.y()) << '\n';
        }
        g << "\n\n";
        for (const Contact& c : contacts) {
          const Finger& finger = f.scene.fingers[static_cast<std::size_t>(c.finger)];
          FingerVec q = FingerVec::Zero();
          const Vec3 tip = pose.position + pose.R * c.p_OC;
          if (inverse_kinematics(finger, 2, tip, q) != IkStatus::Ok) throw Failure("optimal grasp: IK failed");
          FingerKinematics fk;
          forward_kinematics(finger, q, fk);
          for (int l = 0; l < finger.dofs(); ++l)
            g << num(fk.joint_origin[static_cast<std::size_t>(l)].x()) << ' ' << num(fk.joint_origin[static_cast<std::size_t>(l)].y()) << '\n';
          g << num(fk.tip.x()) << ' ' << num(fk.tip.y()) << "\n\n\n";
        }
        for (const Contact& c : contacts) {
          const Vec3 p = pose.position + pose.R * c.p_OC;
          g << num(p.x()) << ' ' << num(p.y()) << '\n';
        }
        g << "\n\n" << num(pose.position.x()) << ' ' << num(pose.position.y()) << '\n';
        write_file(dir / "grasp.dat", g.str());
        char title[200];
        std::snprintf(title, sizeof title, "Optimal pinch: y_t = %.3f m, y_c = %.3f m, MU = %.4f", y_t, y_c,
                      m.mu_T[static_cast<std::size_t>(m.best)]);
        write_file(dir / "grasp.gp",
                   grasp_script("set terminal pngcairo size 800,700 enhanced font 'Sans,12'", "grasp.png", title,
                                "{/Symbol m}_T") +
                       grasp_script("set terminal svg size 800,700 dynamic noenhanced font 'Sans,12'", "grasp.svg", title,
                                    "\xce\xbc_T"));
        run_gnuplot(dir, "map.gp");
        run_gnuplot(dir, "grasp.gp");
        summary["figures"] = {(dir / "map.png").string(), (dir / "map.svg").string(), (dir / "grasp.png").string(),
                              (dir / "grasp.svg").string()};
      }
    }
    std::cout << summary.dump(2) << "\n";
  });
}

const bool registered = add_command("map", "sweep the peg-in-hole pinch map (paper Fig. 5)", setup_map);

}  // namespace
}  // namespace regrasp::cli
