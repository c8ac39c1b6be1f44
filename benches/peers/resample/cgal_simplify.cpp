// CGAL's point-set down-sampling, timed: the peers of `pss downsample` in run.sh.
//
//   cgal_simplify grid INPUT.xyz OUTPUT.xyz TARGET [REPEAT]
//   cgal_simplify wlop INPUT.xyz OUTPUT.xyz TARGET THREADS [RADIUS]
//
// grid: CGAL::grid_simplify_point_set keeps one point per occupied cell of a grid of
// cell size ε, so its count follows from ε. ε is bisected (geometrically, between 1e-6 and
// 1 of the bounding-box diagonal) until the count is within 0.5% of TARGET (or the closest
// count after 60 steps); the best time of REPEAT runs at that ε is printed, on a fresh copy
// of the input each time (the copy is not timed). Sequential (CGAL has no parallel version).
//
// wlop: CGAL::wlop_simplify_and_regularize_point_set with select_percentage set so that
// CGAL's own count, floor(N · percentage / 100), is TARGET; neighbor_radius RADIUS if
// given and > 0, else CGAL's default (8 × the average 6-neighbour spacing, computed inside
// the timed call); 35 iterations (the default); no density weights. THREADS = 1 runs the
// Sequential_tag version, more runs the Parallel_tag (TBB) version limited to THREADS.
//
// Prints one line: "<method> ...: N -> M points in T s". Times are of the simplification
// call only (file I/O excluded).
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/grid_simplify_point_set.h>
#include <CGAL/wlop_simplify_and_regularize_point_set.h>
#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <string>
#include <vector>

#include "xyz.h"

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;

static double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

static std::size_t grid_count(const std::vector<Point>& input, double cell, std::vector<Point>* kept,
                              double* seconds) {
  std::vector<Point> points = input;
  const auto start = std::chrono::steady_clock::now();
  points.erase(CGAL::grid_simplify_point_set(points, cell), points.end());
  if (seconds) *seconds = seconds_since(start);
  if (kept) *kept = points;
  return points.size();
}

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr,
                 "usage: %s grid INPUT OUTPUT TARGET [REPEAT]\n"
                 "       %s wlop INPUT OUTPUT TARGET THREADS [RADIUS]\n",
                 argv[0], argv[0]);
    return 2;
  }
  const std::string method = argv[1];
  std::vector<std::array<double, 3>> raw;
  if (!read_xyz(argv[2], raw)) {
    std::fprintf(stderr, "cannot read %s\n", argv[2]);
    return 1;
  }
  std::vector<Point> input;
  input.reserve(raw.size());
  for (const auto& p : raw) input.emplace_back(p[0], p[1], p[2]);
  const long target = std::atol(argv[4]);
  if (target <= 0 || target > static_cast<long>(input.size())) {
    std::fprintf(stderr, "target %ld: must be in 1..%zu\n", target, input.size());
    return 2;
  }
  const auto get = [](const Point& p) { return std::array<double, 3>{p.x(), p.y(), p.z()}; };
  std::vector<Point> out;
  if (method == "grid") {
    const int repeat = argc > 5 ? std::max(1, std::atoi(argv[5])) : 1;
    const CGAL::Bbox_3 box = CGAL::bbox_3(input.begin(), input.end());
    const double diag = std::sqrt(std::pow(box.xmax() - box.xmin(), 2) + std::pow(box.ymax() - box.ymin(), 2) +
                                  std::pow(box.zmax() - box.zmin(), 2));
    double lo = 1e-6 * diag, hi = diag, best_cell = hi;
    long best = -1;
    int steps = 0;
    for (; steps < 60; ++steps) {
      const double cell = std::sqrt(lo * hi);
      const long n = static_cast<long>(grid_count(input, cell, nullptr, nullptr));
      if (best < 0 || std::labs(n - target) < std::labs(best - target)) {
        best = n;
        best_cell = cell;
      }
      if (std::labs(n - target) * 200 <= target) break;
      if (n > target) lo = cell; else hi = cell;
    }
    double time = 1e300;
    for (int k = 0; k < repeat; ++k) {
      double s;
      grid_count(input, best_cell, &out, &s);
      time = std::min(time, s);
    }
    std::printf("cgal grid_simplify cell %.6e (%d bisection steps, best of %d): %zu -> %zu points in %.6f s\n",
                best_cell, steps + 1, repeat, input.size(), out.size(), time);
  } else if (method == "wlop") {
    if (argc < 6) {
      std::fprintf(stderr, "wlop needs THREADS\n");
      return 2;
    }
    const int threads = std::max(1, std::atoi(argv[5]));
    const double radius = argc > 6 ? std::atof(argv[6]) : -1.0;
    // CGAL keeps floor(N · percentage / 100) points: aim half a point above TARGET.
    const double percentage = 100.0 * (static_cast<double>(target) + 0.5) / static_cast<double>(input.size());
    auto params = CGAL::parameters::select_percentage(percentage).number_of_iterations(35);
    std::vector<Point> points = input;  // WLOP shuffles its input
    const auto start = std::chrono::steady_clock::now();
    if (threads == 1) {
      if (radius > 0)
        CGAL::wlop_simplify_and_regularize_point_set<CGAL::Sequential_tag>(points, std::back_inserter(out),
                                                                          params.neighbor_radius(radius));
      else
        CGAL::wlop_simplify_and_regularize_point_set<CGAL::Sequential_tag>(points, std::back_inserter(out), params);
    } else {
#ifdef CGAL_LINKED_WITH_TBB
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
      if (radius > 0)
        CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_tag>(points, std::back_inserter(out),
                                                                        params.neighbor_radius(radius));
      else
        CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_tag>(points, std::back_inserter(out), params);
#else
      std::fprintf(stderr, "built without TBB: no parallel WLOP\n");
      return 2;
#endif
    }
    const double time = seconds_since(start);
    std::printf("cgal wlop select_percentage %.6f radius %s threads %d: %zu -> %zu points in %.6f s\n", percentage,
                radius > 0 ? std::to_string(radius).c_str() : "default(8x avg spacing)", threads, input.size(),
                out.size(), time);
  } else {
    std::fprintf(stderr, "unknown method %s\n", method.c_str());
    return 2;
  }
  if (!write_xyz(argv[3], out, get)) {
    std::fprintf(stderr, "cannot write %s\n", argv[3]);
    return 1;
  }
  return 0;
}
