// PCL's moving least squares on a point cloud, timed: the peer of pss-mls in run.sh.
//
//   pcl_mls INPUT.pcd|INPUT.ply OUTPUT.ply RADIUS H THREADS [simple|orthogonal] [REPEAT] [QUERIES]
//
// RADIUS is the neighbour search radius, H the Gaussian's scale (PCL's weight is
// exp(-d²/sqr_gauss_param); sqr_gauss_param = H² makes it the same weight as pss-mls's
// Gaussian exp(-d²/h²)). Degree 2, normals computed, no up-sampling. Prints the best time of
// REPEAT runs of process(), which includes building PCL's kd-tree. With QUERIES (a .pcd or .ply),
// the output is those points projected instead of the input's (PCL's DISTINCT_CLOUD: each query
// onto the local polynomial of its nearest input point).
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s INPUT OUTPUT RADIUS H THREADS [simple|orthogonal] [REPEAT]\n", argv[0]);
    return 2;
  }
  const double radius = std::atof(argv[3]);
  const double h = std::atof(argv[4]);
  const int threads = std::atoi(argv[5]);
  const std::string method = argc > 6 ? argv[6] : "simple";
  const int repeat = argc > 7 ? std::atoi(argv[7]) : 1;
  const auto load = [](const std::string& path, pcl::PointCloud<pcl::PointXYZ>& c) {
    const bool pcd = path.size() > 4 && path.substr(path.size() - 4) == ".pcd";
    const int read = pcd ? pcl::io::loadPCDFile(path, c) : pcl::io::loadPLYFile(path, c);
    if (read < 0 || c.empty()) {
      std::fprintf(stderr, "cannot read %s\n", path.c_str());
      return false;
    }
    return true;
  };
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  if (!load(argv[1], *cloud)) return 1;
  pcl::PointCloud<pcl::PointXYZ>::Ptr queries;
  if (argc > 8) {
    queries.reset(new pcl::PointCloud<pcl::PointXYZ>);
    if (!load(argv[8], *queries)) return 1;
  }
  pcl::PointCloud<pcl::PointNormal> out;
  double best = 1e300;
  for (int k = 0; k < repeat; ++k) {
    pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
    mls.setInputCloud(cloud);
    mls.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    mls.setSearchRadius(radius);
    mls.setSqrGaussParam(h * h);
    mls.setPolynomialOrder(2);
    mls.setComputeNormals(true);
    mls.setNumberOfThreads(threads);
    if (queries) {
      mls.setUpsamplingMethod(pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal>::DISTINCT_CLOUD);
      mls.setDistinctCloud(queries);
    } else {
      mls.setUpsamplingMethod(pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal>::NONE);
    }
    mls.setProjectionMethod(method == "orthogonal" ? pcl::MLSResult::ORTHOGONAL : pcl::MLSResult::SIMPLE);
    out.clear();
    const auto start = std::chrono::steady_clock::now();
    mls.process(out);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (s < best) best = s;
  }
  const size_t n = cloud->size();
  std::printf("pcl %s degree 2 radius %.6e threads %d: %zu points in %.3f s = %.0f points/s (%zu out)\n",
              method.c_str(), radius, threads, n, best, n / best, out.size());
  if (pcl::io::savePLYFileBinary(argv[2], out) < 0) {
    std::fprintf(stderr, "cannot write %s\n", argv[2]);
    return 1;
  }
  return 0;
}
