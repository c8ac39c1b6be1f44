// PCL's moving-least-squares up-sampling, timed: the peer of `pss upsample` in run.sh.
//
//   pcl_upsample local   INPUT.xyz OUTPUT.xyz SEARCH_RADIUS TARGET THREADS [REPEAT]
//   pcl_upsample density INPUT.xyz OUTPUT.xyz SEARCH_RADIUS TARGET THREADS [REPEAT]
//
// Both fit PCL's MLS (degree 2, weight exp(-d²/R²) within the search radius R, which is
// PCL's default sqr_gauss_param = R²) at every input point and sample its local surface:
//
// local:   SAMPLE_LOCAL_PLANE, every point of a square grid of step s inside the disc of
//          radius R/2 (setUpsamplingRadius(R/2), setUpsamplingStepSize(s)) around each
//          input point, projected onto the local polynomial. s is bisected until the output
//          count is within 0.5% of TARGET (or the closest after 40 steps). Every input point
//          gets the same grid, so the count is N · k (k grid points in the disc): TARGET can
//          only be approached to the nearest attainable multiple of N.
// density: RANDOM_UNIFORM_DENSITY, setPointDensity(D): each input point with k neighbours
//          adds floor(D / 2 / k) random points of its disc of radius R/2 (or keeps itself,
//          projected, if that is 0). D is bisected (integers) the same way. PCL seeds this
//          method's generator from std::random_device: its output differs from run to run.
//
// The tuning runs are untimed; then the best of REPEAT runs of process() at the chosen
// parameter is printed (it includes PCL's kd-tree build), with the output count of the
// last run: "<method> ...: N -> M points in T s". File I/O is excluded.
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "xyz.h"

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Mls = pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointXYZ>;

struct Run {
  std::size_t count;
  double seconds;
};

static Run run(const Cloud::Ptr& input, bool local, double radius, double param, int threads, Cloud& out) {
  Mls mls;
  mls.setInputCloud(input);
  mls.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  mls.setSearchRadius(radius);
  mls.setPolynomialOrder(2);
  mls.setComputeNormals(false);
  mls.setNumberOfThreads(threads);
  if (local) {
    mls.setUpsamplingMethod(Mls::SAMPLE_LOCAL_PLANE);
    mls.setUpsamplingRadius(radius / 2);
    mls.setUpsamplingStepSize(param);
  } else {
    mls.setUpsamplingMethod(Mls::RANDOM_UNIFORM_DENSITY);
    mls.setPointDensity(static_cast<int>(param));
  }
  out.clear();
  const auto start = std::chrono::steady_clock::now();
  mls.process(out);
  return {out.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()};
}

int main(int argc, char** argv) {
  if (argc < 7) {
    std::fprintf(stderr, "usage: %s local|density INPUT OUTPUT SEARCH_RADIUS TARGET THREADS [REPEAT]\n", argv[0]);
    return 2;
  }
  const std::string method = argv[1];
  if (method != "local" && method != "density") {
    std::fprintf(stderr, "unknown method %s\n", method.c_str());
    return 2;
  }
  const bool local = method == "local";
  const double radius = std::atof(argv[4]);
  const long target = std::atol(argv[5]);
  const int threads = std::max(1, std::atoi(argv[6]));
  const int repeat = argc > 7 ? std::max(1, std::atoi(argv[7])) : 1;
  std::vector<std::array<double, 3>> raw;
  if (!read_xyz(argv[2], raw) || !(radius > 0) || target <= 0) {
    std::fprintf(stderr, "cannot read %s, or a bad radius or target\n", argv[2]);
    return 1;
  }
  Cloud::Ptr input(new Cloud);
  for (const auto& p : raw) input->push_back(pcl::PointXYZ(p[0], p[1], p[2]));
  Cloud out;
  // The count falls as the step grows and rises with the density. The step is bracketed
  // around s0, the step of a grid with TARGET / N points in a disc of radius R/2:
  // π (R/2)² / s0² = TARGET / N; the density's upper bracket is found by doubling from 1
  // (hi < 0: not found yet).
  const double s0 = radius / 2 * std::sqrt(3.14159265358979 * input->size() / target);
  double lo = local ? s0 / 3 : 0.0, hi = local ? 3 * s0 : -1.0, best_param = 1;
  long best = -1;
  int steps = 0;
  for (; steps < 40; ++steps) {
    const double param = local ? std::sqrt(lo * hi) : hi < 0 ? std::max(1.0, 2 * lo) : std::floor((lo + hi) / 2);
    const long n = static_cast<long>(run(input, local, radius, param, threads, out).count);
    if (best < 0 || std::labs(n - target) < std::labs(best - target)) {
      best = n;
      best_param = param;
    }
    if (std::labs(n - target) * 200 <= target) break;
    if (local == (n > target)) lo = param; else hi = param;
    if (!local && hi >= 0 && hi - lo <= 1) break;
    if (local && hi / lo < 1 + 1e-6) break;  // the count is a step function of s
  }
  double time = 1e300;
  std::size_t count = 0;
  for (int k = 0; k < repeat; ++k) {
    const Run r = run(input, local, radius, best_param, threads, out);
    time = std::min(time, r.seconds);
    count = r.count;
  }
  std::printf("pcl mls %s radius %.6e %s %.6g threads %d (%d tuning runs, best of %d): %zu -> %zu points in %.6f s\n",
              local ? "SAMPLE_LOCAL_PLANE" : "RANDOM_UNIFORM_DENSITY", radius, local ? "step" : "density",
              best_param, threads, steps + 1, repeat, input->size(), count, time);
  const auto get = [](const pcl::PointXYZ& p) { return std::array<double, 3>{p.x, p.y, p.z}; };
  if (!write_xyz(argv[3], out.points, get)) {
    std::fprintf(stderr, "cannot write %s\n", argv[3]);
    return 1;
  }
  return 0;
}
