// Shortest-augmenting-path solver for the rectangular linear sum assignment problem.
//
// The solver works on an n×m matrix with n ≤ m (the caller transposes otherwise). It assigns
// the rows one at a time: for each new row it runs a Dijkstra-like search over the columns,
// with edge lengths given by reduced costs c(i, j) − u(i) − v(j) ≥ 0 (u, v: dual potentials),
// until it reaches an unassigned column; then it updates the potentials so that every reduced
// cost stays non-negative and the matched edges keep reduced cost 0, and flips the matching
// along the path. Each search costs O(n·m); n searches give O(n²m).
//
// The search is written once, for a "value" type: plain doubles for SolveAssignment, and a
// lexicographic pair (number of forbidden pairs, finite cost) for the maximum-cardinality
// variant. docs/matching.md proves why the pair gives maximum cardinality first and minimum
// cost second, without the precision loss of a large finite penalty.
#include "occplan/matching/assignment.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace occplan::matching {

CostMatrix::CostMatrix(int rows, int cols, double fill) : rows_(rows), cols_(cols) {
  if (rows < 0 || cols < 0) {
    throw std::invalid_argument("CostMatrix: negative size " + std::to_string(rows) + "x" +
                                std::to_string(cols));
  }
  values_.assign(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), fill);
}

CostMatrix::CostMatrix(int rows, int cols, std::vector<double> row_major)
    : rows_(rows), cols_(cols), values_(std::move(row_major)) {
  if (rows < 0 || cols < 0) {
    throw std::invalid_argument("CostMatrix: negative size " + std::to_string(rows) + "x" +
                                std::to_string(cols));
  }
  const std::size_t expected = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (values_.size() != expected) {
    throw std::invalid_argument("CostMatrix: " + std::to_string(rows) + "x" + std::to_string(cols) +
                                " needs " + std::to_string(expected) + " entries, got " +
                                std::to_string(values_.size()));
  }
}

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// Value type of SolveAssignment: the cost itself; +infinity = forbidden (never reached).
struct PlainTraits {
  using Value = double;
  static Value Lift(double cost) { return cost; }
  static Value Zero() { return 0.0; }
  static Value Unreached() { return kInfinity; }
  static bool IsUnreached(Value v) { return !(v < kInfinity); }
  static bool IsFinite(Value v) { return std::isfinite(v); }
};

/// Value type of the maximum-cardinality variant: (forbidden pairs, sum of finite costs),
/// ordered lexicographically. A forbidden entry lifts to (1, 0), a finite one to (0, c). The
/// first component only ever holds small integers, which doubles add exactly.
struct LexValue {
  double forbidden = 0.0;  ///< Number of forbidden pairs (an integer; potentials may be < 0).
  double cost = 0.0;       ///< Sum of finite costs (unit of the costs).
};
inline LexValue operator+(LexValue a, LexValue b) {
  return {a.forbidden + b.forbidden, a.cost + b.cost};
}
inline LexValue operator-(LexValue a, LexValue b) {
  return {a.forbidden - b.forbidden, a.cost - b.cost};
}
inline LexValue& operator+=(LexValue& a, LexValue b) {
  return a = a + b;
}
inline LexValue& operator-=(LexValue& a, LexValue b) {
  return a = a - b;
}
inline bool operator<(LexValue a, LexValue b) {
  return a.forbidden < b.forbidden || (a.forbidden == b.forbidden && a.cost < b.cost);
}
inline bool operator==(LexValue a, LexValue b) {
  return a.forbidden == b.forbidden && a.cost == b.cost;
}

struct LexTraits {
  using Value = LexValue;
  static Value Lift(double cost) {
    return std::isinf(cost) ? LexValue{1.0, 0.0} : LexValue{0.0, cost};
  }
  static Value Zero() { return {}; }
  static Value Unreached() { return {kInfinity, 0.0}; }
  static bool IsUnreached(Value v) { return !(v.forbidden < kInfinity); }
  static bool IsFinite(Value v) { return std::isfinite(v.forbidden) && std::isfinite(v.cost); }
};

/// Work arrays of one solve, sized once.
template <typename Value>
struct SearchState {
  std::vector<Value> row_potential;  ///< u, size n.
  std::vector<Value> col_potential;  ///< v, size m.
  std::vector<Value> shortest;       ///< Reduced distance from the new row, size m.
  std::vector<int> path_row;         ///< Row preceding each column on its path, size m.
  std::vector<int> remaining_cols;   ///< Columns not yet settled in this search.
  std::vector<int> settled_cols;     ///< Columns settled in this search, in order.
  std::vector<int> scanned_rows;     ///< Rows scanned in this search, in order.
};

/// Solves the n×m problem (n ≤ m, row-major `cost`) into row_to_col / col_to_row. Returns the
/// first row that cannot be assigned (no augmenting path over finite entries), or −1 on
/// success. Throws std::overflow_error when a potential leaves the double range.
template <typename Traits>
int SolveRowsIntoCols(const double* cost, int n, int m, std::vector<int>& row_to_col,
                      std::vector<int>& col_to_row) {
  using Value = typename Traits::Value;
  SearchState<Value> s;
  s.row_potential.assign(n, Traits::Zero());
  s.col_potential.assign(m, Traits::Zero());
  s.shortest.resize(m);
  s.path_row.resize(m);
  s.remaining_cols.resize(m);
  s.settled_cols.reserve(m);
  s.scanned_rows.reserve(n);
  row_to_col.assign(n, -1);
  col_to_row.assign(m, -1);

  for (int new_row = 0; new_row < n; ++new_row) {
    for (int j = 0; j < m; ++j) {
      s.shortest[j] = Traits::Unreached();
      s.path_row[j] = -1;
      s.remaining_cols[j] = j;
    }
    int num_remaining = m;
    int* const remaining = s.remaining_cols.data();
    Value* const shortest = s.shortest.data();
    int* const path_row = s.path_row.data();
    const Value* const col_potential = s.col_potential.data();
    s.settled_cols.clear();
    s.scanned_rows.clear();

    Value distance = Traits::Zero();  // distance of the column settled last
    int row = new_row;
    int sink = -1;
    while (sink < 0) {
      s.scanned_rows.push_back(row);
      const double* row_costs = cost + static_cast<std::size_t>(row) * m;
      const Value base = distance - s.row_potential[row];
      Value lowest = Traits::Unreached();
      int lowest_slot = -1;
      bool lowest_is_free = false;
      for (int slot = 0; slot < num_remaining; ++slot) {
        const int j = remaining[slot];
        const Value reduced = base + Traits::Lift(row_costs[j]) - col_potential[j];
        Value distance_j = shortest[j];
        if (reduced < distance_j) {
          path_row[j] = row;
          shortest[j] = distance_j = reduced;
        }
        // On equal distance prefer a free column: the search ends sooner.
        if (distance_j < lowest ||
            (distance_j == lowest && !lowest_is_free && lowest_slot >= 0 && col_to_row[j] < 0)) {
          lowest = distance_j;
          lowest_slot = slot;
          lowest_is_free = col_to_row[j] < 0;
        }
      }
      if (lowest_slot < 0 || Traits::IsUnreached(lowest)) return new_row;
      distance = lowest;
      const int col = s.remaining_cols[lowest_slot];
      s.remaining_cols[lowest_slot] = s.remaining_cols[--num_remaining];
      s.settled_cols.push_back(col);
      if (col_to_row[col] < 0) {
        sink = col;
      } else {
        row = col_to_row[col];
      }
    }

    // Potentials: keep reduced costs ≥ 0 and 0 on the matched edges and on the new path.
    s.row_potential[new_row] += distance;
    for (std::size_t k = 1; k < s.scanned_rows.size(); ++k) {
      const int i = s.scanned_rows[k];
      s.row_potential[i] += distance - s.shortest[row_to_col[i]];
    }
    for (const int j : s.settled_cols) s.col_potential[j] -= distance - s.shortest[j];
    if (!Traits::IsFinite(s.row_potential[new_row])) {
      throw std::overflow_error(
          "linear sum assignment: a dual potential overflowed; the finite costs are too large "
          "in magnitude");
    }

    // Flip the matching along the path from the sink back to the new row.
    int col = sink;
    while (true) {
      const int i = s.path_row[col];
      col_to_row[col] = i;
      std::swap(col, row_to_col[i]);
      if (i == new_row) break;
    }
  }
  return -1;
}

/// What the input check learnt about a valid matrix.
struct MatrixScan {
  bool has_forbidden = false;  ///< Whether some entry is +infinity.
};

MatrixScan ScanMatrix(const double* cost, int rows, int cols) {
  if (rows < 0 || cols < 0) {
    throw std::invalid_argument("linear sum assignment: negative size " + std::to_string(rows) +
                                "x" + std::to_string(cols));
  }
  MatrixScan scan;
  if (rows == 0 || cols == 0) return scan;
  if (cost == nullptr) {
    throw std::invalid_argument("linear sum assignment: null cost pointer for a " +
                                std::to_string(rows) + "x" + std::to_string(cols) + " matrix");
  }
  // Distances and potentials are sums and differences of costs along alternating paths; this
  // conservative limit (not a tight bound) keeps them far below DBL_MAX. The solver still
  // checks its potentials and throws std::overflow_error should one overflow.
  const double n = std::min(rows, cols);
  const double max_magnitude = DBL_MAX / (8.0 * (n + 1.0) * (n + 1.0));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double value = cost[static_cast<std::size_t>(r) * cols + c];
      if (std::isnan(value) || value == -kInfinity || std::fabs(value) > max_magnitude) {
        if (value == kInfinity) {
          scan.has_forbidden = true;
          continue;
        }
        std::ostringstream message;
        message.precision(17);
        message << "linear sum assignment: cost(" << r << ", " << c << ") = " << value;
        if (std::isnan(value)) {
          message << " is NaN";
        } else if (value == -kInfinity) {
          message << " is -infinity (only +infinity, a forbidden pair, is allowed)";
        } else {
          message << " is too large in magnitude (limit " << max_magnitude << " for a " << rows
                  << "x" << cols << " matrix)";
        }
        throw std::invalid_argument(message.str());
      }
    }
  }
  return scan;
}

/// Solves with `Traits` on the original orientation; returns the first unassignable index of
/// the smaller side (in original numbering) or −1, and fills the result's matching.
template <typename Traits>
int SolveOriented(const double* cost, int rows, int cols, AssignmentResult& result) {
  result.row_to_col.assign(rows, -1);
  result.col_to_row.assign(cols, -1);
  if (rows == 0 || cols == 0) return -1;
  if (rows <= cols) {
    return SolveRowsIntoCols<Traits>(cost, rows, cols, result.row_to_col, result.col_to_row);
  }
  std::vector<double> transposed(static_cast<std::size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      transposed[static_cast<std::size_t>(c) * rows + r] =
          cost[static_cast<std::size_t>(r) * cols + c];
    }
  }
  return SolveRowsIntoCols<Traits>(transposed.data(), cols, rows, result.col_to_row,
                                   result.row_to_col);
}

/// Drops forbidden pairs (the lexicographic solve may use them) and sums the costs in increasing
/// row order.
void Finish(const double* cost, int cols, AssignmentResult& result) {
  result.total_cost = 0.0;
  result.num_assigned = 0;
  for (std::size_t r = 0; r < result.row_to_col.size(); ++r) {
    const int c = result.row_to_col[r];
    if (c < 0) continue;
    const double value = cost[r * cols + c];
    if (std::isinf(value)) {
      result.row_to_col[r] = -1;
      result.col_to_row[c] = -1;
      continue;
    }
    result.total_cost += value;
    ++result.num_assigned;
  }
}

}  // namespace

AssignmentResult SolveAssignment(const double* cost, int rows, int cols) {
  ScanMatrix(cost, rows, cols);
  AssignmentResult result;
  const int stuck = SolveOriented<PlainTraits>(cost, rows, cols, result);
  if (stuck >= 0) {
    const char* side = rows <= cols ? "row" : "column";
    throw std::invalid_argument(
        "linear sum assignment: cost matrix is infeasible: no assignment of every " +
        std::string(side) + " of the " + std::to_string(rows) + "x" + std::to_string(cols) +
        " matrix avoids forbidden (+infinity) entries (stuck at " + side + " " +
        std::to_string(stuck) + ")");
  }
  Finish(cost, cols, result);
  return result;
}

AssignmentResult SolveAssignment(const CostMatrix& cost) {
  return SolveAssignment(cost.data(), cost.rows(), cost.cols());
}

AssignmentResult SolveMaxCardinalityAssignment(const double* cost, int rows, int cols) {
  const MatrixScan scan = ScanMatrix(cost, rows, cols);
  AssignmentResult result;
  if (scan.has_forbidden) {
    // Every entry lifts to a finite pair, so a full assignment of the smaller side exists.
    SolveOriented<LexTraits>(cost, rows, cols, result);
  } else {
    SolveOriented<PlainTraits>(cost, rows, cols, result);
  }
  Finish(cost, cols, result);
  return result;
}

AssignmentResult SolveMaxCardinalityAssignment(const CostMatrix& cost) {
  return SolveMaxCardinalityAssignment(cost.data(), cost.rows(), cost.cols());
}

}  // namespace occplan::matching
