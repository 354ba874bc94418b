// Rectangular linear sum assignment: the Hungarian matching used to pair MatchInformer's
// predictions with ground-truth agents in training, and the maximum one-to-one matching of
// the MCC@d occupancy metric. A shortest-augmenting-path solver (Jonker–Volgenant style with
// dual potentials, Crouse 2016, IEEE TAES 52(4)); O(n²m) for an n×m problem, n ≤ m.
// docs/matching.md states the problem, the tie rule and the proofs.
#pragma once

#include <cstddef>
#include <vector>

namespace occplan::matching {

/// A dense cost matrix, row-major. Entries are costs (any unit; the solver only adds and
/// compares them); +infinity marks a forbidden pair.
class CostMatrix {
 public:
  CostMatrix() = default;
  /// A rows × cols matrix filled with `fill`. Throws std::invalid_argument on negative sizes.
  CostMatrix(int rows, int cols, double fill = 0.0);
  /// A rows × cols matrix taking `row_major` (size rows·cols). Throws std::invalid_argument
  /// when the size does not match or a dimension is negative.
  CostMatrix(int rows, int cols, std::vector<double> row_major);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  /// Entry (r, c); unchecked, like std::vector::operator[].
  double& operator()(int r, int c) { return values_[static_cast<std::size_t>(r) * cols_ + c]; }
  double operator()(int r, int c) const { return values_[static_cast<std::size_t>(r) * cols_ + c]; }
  /// The entries, row-major (size rows·cols).
  const std::vector<double>& values() const { return values_; }
  const double* data() const { return values_.data(); }

 private:
  int rows_ = 0;                ///< Number of rows (≥ 0).
  int cols_ = 0;                ///< Number of columns (≥ 0).
  std::vector<double> values_;  ///< Entries, row-major, size rows_·cols_.
};

/// An assignment of rows to columns.
struct AssignmentResult {
  /// For each row, the column assigned to it, or −1 when the row is unassigned. Size rows.
  std::vector<int> row_to_col;
  /// For each column, the row assigned to it, or −1 when the column is unassigned. Size cols.
  std::vector<int> col_to_row;
  /// Sum of the costs of the assigned pairs, added in increasing row order (same unit as the
  /// costs); 0 when nothing is assigned. Never includes a forbidden (+infinity) pair.
  double total_cost = 0.0;
  /// Number of assigned pairs (≤ min(rows, cols)).
  int num_assigned = 0;
};

/// Minimum-cost assignment of min(rows, cols) pairs, as scipy.optimize.linear_sum_assignment:
/// every row is assigned when rows ≤ cols, every column when cols < rows. `cost` is row-major
/// (rows·cols entries). +infinity marks a forbidden pair; throws std::invalid_argument
/// ("... infeasible ...") when no assignment of the smaller side avoids forbidden pairs.
/// Throws std::invalid_argument naming the row and column of a NaN or −infinity entry, on
/// negative sizes, and on finite costs too large in magnitude to add safely (see
/// docs/matching.md); std::overflow_error should a dual potential still overflow. A 0×m or
/// n×0 matrix gives an empty assignment. Deterministic: the same matrix always gives the same
/// assignment, also when several assignments are optimal.
AssignmentResult SolveAssignment(const double* cost, int rows, int cols);
AssignmentResult SolveAssignment(const CostMatrix& cost);

/// Maximum-cardinality minimum-cost assignment: first maximises the number of assigned pairs
/// using only finite entries (+infinity = forbidden), then minimises the total cost among the
/// assignments of that size. Never throws for infeasibility: rows or columns that cannot be
/// matched stay −1. Same input errors and determinism as SolveAssignment; when the matrix has
/// no forbidden entry the result equals SolveAssignment's.
AssignmentResult SolveMaxCardinalityAssignment(const double* cost, int rows, int cols);
AssignmentResult SolveMaxCardinalityAssignment(const CostMatrix& cost);

}  // namespace occplan::matching
