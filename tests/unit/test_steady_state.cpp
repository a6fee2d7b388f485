// The steady-state estimator of the summary (io/summary.h, steadyState) is
// one definition implemented twice: here in C++ and in
// scripts/analysis/drag_law.py (steady_speed).  Both tests read the same
// cases (tests/python/steady_state_cases.txt, written by the Python half)
// and must reproduce the stored numbers to 1e-12; a hand-computed case pins
// the definition itself (the same one as tests/python/test_steady_state.py).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "granular_drag/io/summary.h"

using namespace granular_drag;

namespace {

constexpr double kTol = 1e-12;

void expectClose(double got, double want, const std::string& what) {
  if (std::isnan(want)) {
    EXPECT_TRUE(std::isnan(got)) << what << ": " << got << ", expected NaN";
  } else {
    EXPECT_LE(std::fabs(got - want), kTol * std::max(1.0, std::fabs(want)))
        << what << ": " << got << " != " << want;
  }
}

struct Case {
  std::string name, transient;
  double mean = 0, stderr_ = 0, t0 = 0;
  size_t samples = 0;
  std::vector<double> t, v;
};

std::vector<Case> readCases() {
  std::ifstream f(std::string(GD_SOURCE_DIR) + "/tests/python/steady_state_cases.txt");
  std::vector<Case> out;
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream in(line);
    std::string tag;
    if (!(in >> tag) || tag[0] == '#') continue;
    if (tag == "case") {
      Case c;
      std::string m, s, t0;
      in >> c.name >> c.transient >> m >> s >> t0 >> c.samples;
      c.mean = std::strtod(m.c_str(), nullptr);  // strtod reads "nan"
      c.stderr_ = std::strtod(s.c_str(), nullptr);
      c.t0 = std::strtod(t0.c_str(), nullptr);
      out.push_back(c);
    } else if (!out.empty() && (tag == "t" || tag == "v")) {
      std::vector<double>& dst = tag == "t" ? out.back().t : out.back().v;
      std::string x;
      while (in >> x) dst.push_back(std::strtod(x.c_str(), nullptr));
    }
  }
  return out;
}

}  // namespace

TEST(SteadyState, HandComputedCase) {
  // 28 samples at t = 0.5 i: five at 5, then 0, 1, 0, 1, ... (23 samples);
  // MSER-5 truncates at i0 = 5; mean 11/23 over all 23; stderr from 20
  // batches of one sample about their mean 1/2: sqrt(5/19/20) = sqrt(1/76).
  std::vector<double> t, v;
  for (int i = 0; i < 28; ++i) {
    t.push_back(0.5 * i);
    v.push_back(i < 5 ? 5.0 : (i - 5) % 2);
  }
  for (double setting : {-1.0, 2.5, 2.25}) {
    const SteadyStats s = steadyState(t, v, setting);
    const std::string what = "transient setting " + std::to_string(setting);
    expectClose(s.mean, 11.0 / 23.0, what + " mean");
    expectClose(s.stderr_, std::sqrt(1.0 / 76.0), what + " stderr");
    expectClose(s.transient, 2.5, what + " transient");
    EXPECT_EQ(s.samples, 23u) << what;
  }
}

TEST(SteadyState, AgreesWithTheAnalysisOnTheSharedCases) {
  const std::vector<Case> cases = readCases();
  ASSERT_EQ(cases.size(), 10u) << "tests/python/steady_state_cases.txt missing or changed";
  for (const Case& c : cases) {
    ASSERT_EQ(c.t.size(), c.v.size()) << c.name;
    const double setting = c.transient == "auto" ? -1.0 : std::strtod(c.transient.c_str(), nullptr);
    const SteadyStats s = steadyState(c.t, c.v, setting);
    expectClose(s.mean, c.mean, c.name + " mean");
    expectClose(s.stderr_, c.stderr_, c.name + " stderr");
    expectClose(s.transient, c.t0, c.name + " transient");
    EXPECT_EQ(s.samples, c.samples) << c.name;
  }
}
