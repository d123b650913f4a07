// Reference data for tests/test_opw.py: prints ikfast's IRB2400 solutions over opw_kinematics'
// abb2400_ikfast_tests grid (every k-th pose). Build beside that repository's test/ikfast.h and
// test/abb_irb2400_manipulator_ikfast_solver.cpp (Jmeyer1292/opw_kinematics, Apache-2.0):
//   g++ -O1 -I. -DIKFAST_NO_MAIN -o grid ikfast_irb2400_grid.cpp abb_irb2400_manipulator_ikfast_solver.cpp
//   ./grid 1 | awk '$1 % 101 == 0'
#define IKFAST_HAS_LIBRARY
#include "ikfast.h"
#include <cstdio>
#include <vector>
#include <cstdlib>
using namespace ikfast;
bool ComputeIk(const double*, const double*, const double*, IkSolutionListBase<double>&);
int main(int argc, char** argv) {
  int step = argc > 1 ? atoi(argv[1]) : 1;
  for (int index = 0; index < 40000; index += step) {
    int y = index % 100, z = index / 100;
    double t[3] = {0.75, y * 0.01 - 0.5, 0.5 + z * 0.01};
    double r[9] = {1,0,0, 0,1,0, 0,0,1};
    IkSolutionList<double> sols;
    ComputeIk(t, r, nullptr, sols);
    std::vector<double> v(6);
    for (size_t i = 0; i < sols.GetNumSolutions(); ++i) {
      sols.GetSolution(i).GetSolution(v.data(), nullptr);
      printf("%d %.17g %.17g %.17g %.17g %.17g %.17g\n", index, v[0], v[1], v[2], v[3], v[4], v[5]);
    }
    if (sols.GetNumSolutions() == 0) printf("%d none\n", index);
  }
}
