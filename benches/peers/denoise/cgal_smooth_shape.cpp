// CGAL's curvature-flow shape smoothing (Polygon_mesh_processing::smooth_shape, Desbrun et
// al. 1999 implicit fairing) as a peer of `pss denoise`:
//   cgal_smooth_shape TIME ITERATIONS IN.off OUT.off
// Prints the smoothing time in seconds (file I/O excluded) on stdout.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/smooth_shape.h>
#include <CGAL/Surface_mesh.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: " << argv[0] << " TIME ITERATIONS IN.off OUT.off\n";
    return 2;
  }
  const double time = std::atof(argv[1]);
  const unsigned iterations = static_cast<unsigned>(std::atoi(argv[2]));
  Mesh mesh;
  std::ifstream in(argv[3]);
  if (!in || !CGAL::IO::read_OFF(in, mesh) || mesh.is_empty()) {
    std::cerr << "cannot read " << argv[3] << "\n";
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  PMP::smooth_shape(mesh, time, CGAL::parameters::number_of_iterations(iterations));
  const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
  std::ofstream out(argv[4]);
  out.precision(17);
  if (!out || !CGAL::IO::write_OFF(out, mesh)) {
    std::cerr << "cannot write " << argv[4] << "\n";
    return 1;
  }
  std::cout << took.count() << "\n";
  return 0;
}
