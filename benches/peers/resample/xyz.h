// Plain-text point files for the resampling peers: one point a line, the first three
// numbers are x y z (pss writes positions, then normals if any); lines that do not start
// with three numbers are skipped.
#pragma once

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

inline bool read_xyz(const char* path, std::vector<std::array<double, 3>>& out) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::array<double, 3> p;
    if (s >> p[0] >> p[1] >> p[2]) out.push_back(p);
  }
  return !out.empty();
}

template <class Range, class Get>
bool write_xyz(const char* path, const Range& points, Get get) {
  std::FILE* f = std::fopen(path, "w");
  if (!f) return false;
  for (const auto& p : points) {
    const std::array<double, 3> q = get(p);
    std::fprintf(f, "%.9g %.9g %.9g\n", q[0], q[1], q[2]);
  }
  return std::fclose(f) == 0;
}
