// Tests of the rectangular linear sum assignment solver: hand-solved cases, exhaustive
// comparison with brute force on thousands of small matrices, input errors, a large random
// problem against a greedy assignment, and SciPy's optimal costs on a committed file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "occplan/matching/assignment.h"
#include "test_utils.h"

namespace occplan::matching {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Checks that `result` is a consistent matching of a rows × cols matrix that uses no
/// forbidden pair, and that its total cost and count match its pairs.
void ExpectValidMatching(const CostMatrix& cost, const AssignmentResult& result) {
  ASSERT_EQ(static_cast<int>(result.row_to_col.size()), cost.rows());
  ASSERT_EQ(static_cast<int>(result.col_to_row.size()), cost.cols());
  int assigned = 0;
  double total = 0.0;
  for (int r = 0; r < cost.rows(); ++r) {
    const int c = result.row_to_col[r];
    if (c < 0) {
      EXPECT_EQ(c, -1);
      continue;
    }
    ASSERT_LT(c, cost.cols());
    EXPECT_EQ(result.col_to_row[c], r) << "row " << r << " -> col " << c;
    EXPECT_FALSE(std::isinf(cost(r, c))) << "forbidden pair (" << r << ", " << c << ") used";
    total += cost(r, c);
    ++assigned;
  }
  int assigned_cols = 0;
  for (int c = 0; c < cost.cols(); ++c) {
    const int r = result.col_to_row[c];
    if (r < 0) {
      EXPECT_EQ(r, -1);
      continue;
    }
    ASSERT_LT(r, cost.rows());
    EXPECT_EQ(result.row_to_col[r], c);
    ++assigned_cols;
  }
  EXPECT_EQ(assigned, assigned_cols);
  EXPECT_EQ(result.num_assigned, assigned);
  EXPECT_DOUBLE_EQ(result.total_cost, total);
}

/// The optimum found by enumerating every injection of the smaller side into the larger one.
struct BruteForceOptimum {
  bool full_feasible = false;          ///< Some injection avoids every forbidden pair.
  double full_cost = kInf;             ///< Minimum cost of such an injection.
  int max_cardinality = 0;             ///< Most finite pairs any injection has.
  double max_cardinality_cost = kInf;  ///< Minimum finite cost among those injections.
};

BruteForceOptimum BruteForce(const CostMatrix& cost) {
  const bool rows_small = cost.rows() <= cost.cols();
  const int small = rows_small ? cost.rows() : cost.cols();
  const int large = rows_small ? cost.cols() : cost.rows();
  auto entry = [&](int s, int l) { return rows_small ? cost(s, l) : cost(l, s); };
  BruteForceOptimum best;
  best.max_cardinality = -1;
  std::vector<bool> used(large, false);
  // Depth-first over injections; `finite` and `sum` describe the finite pairs so far.
  std::function<void(int, int, double)> visit = [&](int s, int finite, double sum) {
    if (s == small) {
      if (finite == small && sum < best.full_cost) {
        best.full_feasible = true;
        best.full_cost = sum;
      }
      if (finite > best.max_cardinality ||
          (finite == best.max_cardinality && sum < best.max_cardinality_cost)) {
        best.max_cardinality = finite;
        best.max_cardinality_cost = sum;
      }
      return;
    }
    for (int l = 0; l < large; ++l) {
      if (used[l]) continue;
      used[l] = true;
      const double value = entry(s, l);
      if (std::isinf(value)) {
        visit(s + 1, finite, sum);
      } else {
        visit(s + 1, finite + 1, sum + value);
      }
      used[l] = false;
    }
  };
  visit(0, 0, 0.0);
  if (small == 0) best.max_cardinality_cost = 0.0;
  return best;
}

bool SameAssignment(const AssignmentResult& a, const AssignmentResult& b) {
  return a.row_to_col == b.row_to_col && a.col_to_row == b.col_to_row &&
         a.total_cost == b.total_cost && a.num_assigned == b.num_assigned;
}

CostMatrix Transposed(const CostMatrix& cost) {
  CostMatrix t(cost.cols(), cost.rows());
  for (int r = 0; r < cost.rows(); ++r) {
    for (int c = 0; c < cost.cols(); ++c) t(c, r) = cost(r, c);
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// Hand-solved cases.

TEST(Assignment, SquareThreeByThree) {
  // Row 0 takes column 1 (1), row 1 column 0 (2), row 2 column 2 (2): total 5. Every other
  // permutation costs more: (0,1,2) 4+0+2=6, (0,2,1) 4+5+2=11, (1,2,0) 1+5+3=9,
  // (2,0,1) 3+2+2=7, (2,1,0) 3+0+3=6.
  const CostMatrix cost(3, 3, {4, 1, 3, 2, 0, 5, 3, 2, 2});
  const AssignmentResult result = SolveAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.row_to_col, (std::vector<int>{1, 0, 2}));
  EXPECT_EQ(result.col_to_row, (std::vector<int>{1, 0, 2}));
  EXPECT_EQ(result.total_cost, 5.0);
  EXPECT_EQ(result.num_assigned, 3);
}

TEST(Assignment, WideMatrixAssignsEveryRow) {
  // Two rows, four columns: the cheapest entries are in different columns (1 and 3).
  const CostMatrix cost(2, 4, {9, 1, 9, 9, 9, 9, 9, 2});
  const AssignmentResult result = SolveAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.row_to_col, (std::vector<int>{1, 3}));
  EXPECT_EQ(result.col_to_row, (std::vector<int>{-1, 0, -1, 1}));
  EXPECT_EQ(result.total_cost, 3.0);
}

TEST(Assignment, TallMatrixAssignsEveryColumn) {
  // Four rows, two columns: both columns prefer row 2, which only one can have. Column 0 at
  // row 2 (1) + column 1 at row 3 (3) = 4 beats column 0 at row 0 (5) + column 1 at row 2 (0).
  const CostMatrix cost(4, 2, {5, 7, 6, 8, 1, 0, 9, 3});
  const AssignmentResult result = SolveAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.col_to_row, (std::vector<int>{2, 3}));
  EXPECT_EQ(result.row_to_col, (std::vector<int>{-1, -1, 0, 1}));
  EXPECT_EQ(result.total_cost, 4.0);
  EXPECT_EQ(result.num_assigned, 2);
}

TEST(Assignment, NegativeCosts) {
  const CostMatrix cost(2, 2, {-1, -5, -3, -4});
  const AssignmentResult result = SolveAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.total_cost, -8.0);  // -5 (0,1) + -3 (1,0) beats -1 + -4
  EXPECT_EQ(result.row_to_col, (std::vector<int>{1, 0}));
}

TEST(Assignment, ForbiddenPairsAreAvoided) {
  const CostMatrix cost(2, 2, {kInf, 10, 1, kInf});
  const AssignmentResult result = SolveAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.row_to_col, (std::vector<int>{1, 0}));
  EXPECT_EQ(result.total_cost, 11.0);
}

TEST(Assignment, InfeasibleMatrixThrows) {
  // Both rows can only use column 0.
  const CostMatrix cost(2, 3, {1, kInf, kInf, 2, kInf, kInf});
  try {
    SolveAssignment(cost);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("infeasible"), std::string::npos) << e.what();
  }
  // The same for the tall orientation.
  EXPECT_THROW(SolveAssignment(Transposed(cost)), std::invalid_argument);
  // A row with no finite entry at all.
  EXPECT_THROW(SolveAssignment(CostMatrix(1, 2, {kInf, kInf})), std::invalid_argument);
}

TEST(MaxCardinalityAssignment, CardinalityComesBeforeCost) {
  // Pairing row 0 with column 0 costs 0 but leaves row 1 unmatchable; the maximum matching
  // has two pairs at cost 1000 + 1.
  const CostMatrix cost(2, 2, {0, 1000, 1, kInf});
  const AssignmentResult result = SolveMaxCardinalityAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.num_assigned, 2);
  EXPECT_EQ(result.row_to_col, (std::vector<int>{1, 0}));
  EXPECT_EQ(result.total_cost, 1001.0);
}

TEST(MaxCardinalityAssignment, UnmatchableRowsStayUnassigned) {
  // Rows 0 and 1 can only use column 0; the cheaper of them (row 1) gets it, row 2 keeps
  // its own column.
  const CostMatrix cost(3, 3, {5, kInf, kInf, 2, kInf, kInf, kInf, kInf, 7});
  const AssignmentResult result = SolveMaxCardinalityAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.num_assigned, 2);
  EXPECT_EQ(result.row_to_col, (std::vector<int>{-1, 0, 2}));
  EXPECT_EQ(result.col_to_row, (std::vector<int>{1, -1, 2}));
  EXPECT_EQ(result.total_cost, 9.0);
  EXPECT_THROW(SolveAssignment(cost), std::invalid_argument);
}

TEST(MaxCardinalityAssignment, AllForbiddenGivesNothing) {
  const CostMatrix cost(2, 3, kInf);
  const AssignmentResult result = SolveMaxCardinalityAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.num_assigned, 0);
  EXPECT_EQ(result.total_cost, 0.0);
  EXPECT_EQ(result.row_to_col, (std::vector<int>{-1, -1}));
}

TEST(MaxCardinalityAssignment, HugeFiniteCostsBesideForbiddenOnes) {
  // A finite penalty M above every finite cost could not tell 1e200 + 1 from 1e200; the
  // lexicographic solve keeps the small costs exact beside the huge one.
  const CostMatrix cost(3, 3, {1e200, kInf, kInf, kInf, 1, 2, kInf, 3, 5});
  const AssignmentResult result = SolveMaxCardinalityAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.num_assigned, 3);
  EXPECT_EQ(result.row_to_col, (std::vector<int>{0, 2, 1}));  // 2 + 3 < 1 + 5
}

TEST(Assignment, EmptyMatrices) {
  for (const auto& [rows, cols] : std::vector<std::pair<int, int>>{{0, 0}, {0, 3}, {4, 0}}) {
    const CostMatrix cost(rows, cols);
    for (const AssignmentResult& result :
         {SolveAssignment(cost), SolveMaxCardinalityAssignment(cost)}) {
      EXPECT_EQ(result.row_to_col, std::vector<int>(rows, -1));
      EXPECT_EQ(result.col_to_row, std::vector<int>(cols, -1));
      EXPECT_EQ(result.num_assigned, 0);
      EXPECT_EQ(result.total_cost, 0.0);
    }
  }
  EXPECT_NO_THROW(SolveAssignment(nullptr, 0, 5));
}

TEST(Assignment, RejectsNanAndMinusInfinityNamingTheEntry) {
  CostMatrix cost(3, 4, 1.0);
  cost(1, 2) = std::numeric_limits<double>::quiet_NaN();
  for (auto solve : {+[](const CostMatrix& m) { return SolveAssignment(m); },
                     +[](const CostMatrix& m) { return SolveMaxCardinalityAssignment(m); }}) {
    try {
      solve(cost);
      FAIL() << "expected std::invalid_argument";
    } catch (const std::invalid_argument& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("(1, 2)"), std::string::npos) << message;
      EXPECT_NE(message.find("NaN"), std::string::npos) << message;
    }
  }
  cost(1, 2) = 1.0;
  cost(2, 0) = -kInf;
  try {
    SolveMaxCardinalityAssignment(cost);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("(2, 0)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("-infinity"), std::string::npos) << e.what();
  }
}

TEST(Assignment, RejectsBadSizesAndHugeCosts) {
  EXPECT_THROW(SolveAssignment(nullptr, -1, 2), std::invalid_argument);
  EXPECT_THROW(SolveAssignment(nullptr, 2, 2), std::invalid_argument);
  EXPECT_THROW(CostMatrix(2, 2, std::vector<double>{1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(CostMatrix(-1, 2), std::invalid_argument);
  const CostMatrix huge(2, 2, {1e307, 1, 1, 1});
  try {
    SolveAssignment(huge);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("too large"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(0, 0)"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------
// Brute force on every shape from 1×1 to 6×6.

enum class CostKind { kSmallIntegers, kSignedIntegers, kReals };

CostMatrix RandomMatrix(int rows, int cols, CostKind kind, double forbidden_density,
                        std::mt19937_64& rng) {
  std::uniform_int_distribution<int> small(0, 3), signed_int(-5, 5);
  std::uniform_real_distribution<double> real(-10.0, 10.0), unit(0.0, 1.0);
  CostMatrix cost(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      switch (kind) {
        case CostKind::kSmallIntegers:
          cost(r, c) = small(rng);
          break;
        case CostKind::kSignedIntegers:
          cost(r, c) = signed_int(rng);
          break;
        case CostKind::kReals:
          cost(r, c) = real(rng);
          break;
      }
      if (unit(rng) < forbidden_density) cost(r, c) = kInf;
    }
  }
  return cost;
}

TEST(AssignmentBruteForce, MatchesEnumerationOnEveryShape) {
  std::mt19937_64 rng(20240611);
  const std::vector<double> densities = {0.0, 0.1, 0.3, 0.6, 0.9};
  int checked = 0, infeasible = 0, partial = 0;
  for (int rows = 1; rows <= 6; ++rows) {
    for (int cols = 1; cols <= 6; ++cols) {
      for (const CostKind kind :
           {CostKind::kSmallIntegers, CostKind::kSignedIntegers, CostKind::kReals}) {
        for (const double density : densities) {
          for (int trial = 0; trial < 12; ++trial) {
            const CostMatrix cost = RandomMatrix(rows, cols, kind, density, rng);
            SCOPED_TRACE(::testing::Message()
                         << rows << "x" << cols << " kind " << static_cast<int>(kind) << " density "
                         << density << " trial " << trial);
            const BruteForceOptimum best = BruteForce(cost);
            // Integer sums are exact in doubles; real sums differ only by rounding order.
            const double tolerance = kind == CostKind::kReals ? 1e-9 : 0.0;

            const AssignmentResult max_card = SolveMaxCardinalityAssignment(cost);
            ExpectValidMatching(cost, max_card);
            EXPECT_EQ(max_card.num_assigned, best.max_cardinality);
            EXPECT_NEAR(max_card.total_cost, best.max_cardinality_cost, tolerance);
            EXPECT_TRUE(SameAssignment(max_card, SolveMaxCardinalityAssignment(cost)));

            if (best.full_feasible) {
              const AssignmentResult full = SolveAssignment(cost);
              ExpectValidMatching(cost, full);
              EXPECT_EQ(full.num_assigned, std::min(rows, cols));
              EXPECT_NEAR(full.total_cost, best.full_cost, tolerance);
              EXPECT_TRUE(SameAssignment(full, SolveAssignment(cost)));
              // The transposed problem has the same optimum.
              EXPECT_NEAR(SolveAssignment(Transposed(cost)).total_cost, best.full_cost, tolerance);
            } else {
              EXPECT_THROW(SolveAssignment(cost), std::invalid_argument);
              ++infeasible;
            }
            if (best.max_cardinality < std::min(rows, cols)) ++partial;
            ++checked;
          }
        }
      }
    }
  }
  EXPECT_EQ(checked, 36 * 3 * 5 * 12);
  // The densities must exercise both outcomes, or the comparison above proves little.
  EXPECT_GT(infeasible, 500);
  EXPECT_GT(partial, 500);
  EXPECT_LT(infeasible, checked - 2000);
}

// ---------------------------------------------------------------------------------------------
// A large problem: valid, and no worse than a greedy assignment.

/// Each row (in order) takes its cheapest free finite column.
AssignmentResult Greedy(const CostMatrix& cost) {
  AssignmentResult result;
  result.row_to_col.assign(cost.rows(), -1);
  result.col_to_row.assign(cost.cols(), -1);
  for (int r = 0; r < cost.rows(); ++r) {
    int best = -1;
    for (int c = 0; c < cost.cols(); ++c) {
      if (result.col_to_row[c] < 0 && !std::isinf(cost(r, c)) &&
          (best < 0 || cost(r, c) < cost(r, best))) {
        best = c;
      }
    }
    if (best < 0) continue;
    result.row_to_col[r] = best;
    result.col_to_row[best] = r;
    result.total_cost += cost(r, best);
    ++result.num_assigned;
  }
  return result;
}

TEST(AssignmentLarge, RandomTwoHundredByFiveHundredBeatsGreedy) {
  std::mt19937_64 rng(7);
  const CostMatrix cost = RandomMatrix(200, 500, CostKind::kReals, 0.0, rng);
  const AssignmentResult result = SolveAssignment(cost);
  ExpectValidMatching(cost, result);
  EXPECT_EQ(result.num_assigned, 200);
  const AssignmentResult greedy = Greedy(cost);
  EXPECT_EQ(greedy.num_assigned, 200);
  EXPECT_LE(result.total_cost, greedy.total_cost);
  // The tall orientation reaches the same optimum.
  const AssignmentResult tall = SolveAssignment(Transposed(cost));
  EXPECT_NEAR(tall.total_cost, result.total_cost, 1e-9 * std::fabs(result.total_cost));
}

TEST(AssignmentLarge, SparseAdmissiblePairsBeatGreedyCardinality) {
  // Evaluation-like: most pairs forbidden, as in MCC@d's distance-gated matching.
  std::mt19937_64 rng(11);
  const CostMatrix cost = RandomMatrix(200, 500, CostKind::kReals, 0.99, rng);
  const AssignmentResult result = SolveMaxCardinalityAssignment(cost);
  ExpectValidMatching(cost, result);
  const AssignmentResult greedy = Greedy(cost);
  EXPECT_GE(result.num_assigned, greedy.num_assigned);
  if (result.num_assigned == greedy.num_assigned) {
    EXPECT_LE(result.total_cost, greedy.total_cost);
  }
}

// ---------------------------------------------------------------------------------------------
// SciPy's optimal costs (tests/data/lsap_reference.txt, written by scripts/lsap_reference.py).

TEST(AssignmentReference, MatchesScipyOptimalCosts) {
  const std::string path = testing::SourceDir() + "/tests/data/lsap_reference.txt";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot open " << path;
  std::string line;
  int problems = 0, infeasible = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream header(line);
    std::string tag, expected;
    int rows = 0, cols = 0;
    ASSERT_TRUE(header >> tag >> rows >> cols >> expected) << path << ": bad line: " << line;
    ASSERT_EQ(tag, "matrix") << path << ": bad line: " << line;
    CostMatrix cost(rows, cols);
    for (int r = 0; r < rows; ++r) {
      ASSERT_TRUE(std::getline(in, line)) << path << ": truncated matrix " << problems;
      std::istringstream values(line);
      for (int c = 0; c < cols; ++c) {
        std::string token;
        ASSERT_TRUE(values >> token) << path << ": short row " << r << " of matrix " << problems;
        cost(r, c) = token == "inf" ? kInf : std::stod(token);
      }
    }
    SCOPED_TRACE(::testing::Message()
                 << path << " matrix " << problems << " (" << rows << "x" << cols << ")");
    if (expected == "infeasible") {
      EXPECT_THROW(SolveAssignment(cost), std::invalid_argument);
      ++infeasible;
    } else {
      const double scipy_cost = std::stod(expected);
      const AssignmentResult result = SolveAssignment(cost);
      ExpectValidMatching(cost, result);
      EXPECT_NEAR(result.total_cost, scipy_cost, 1e-9 * std::max(1.0, std::fabs(scipy_cost)));
    }
    ++problems;
  }
  EXPECT_GE(problems, 50);
  EXPECT_GE(infeasible, 3);
}

}  // namespace
}  // namespace occplan::matching
