// Host side of the solver: the sparse normal equations over the 7 (n + 1) parameters (global
// rigid transform first, then per node q_j, b_j), accumulated in double from the kernels' ICP
// rows and the graph regularisers (REFERENCE.md section 4), and the Levenberg-Marquardt /
// Adam steps (section 5).
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <unordered_map>
#include <vector>

#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/surfel_kernels.h"

namespace semsuper::tracker {

inline constexpr int kBlock = 7;  ///< parameters per block: q (x, y, z, w), then t or b (xyz)

/// Parameters of one frame's deformation: block 0 = T_g, block 1 + j = node j.
struct DeformationParams {
  std::vector<double> x;  ///< 7 (n + 1)
  static DeformationParams identity(std::size_t nodes);
  std::size_t nodes() const { return x.size() / kBlock - 1; }
  Rigid global() const;
  /// GPU node table for the current parameters on the graph's rest positions.
  std::vector<GpuNode> gpu_nodes(const EdGraph& graph) const;
  bool finite() const;
};

/// Block-sparse symmetric J^T J (upper blocks) and J^T r, in double.
class NormalEquations {
 public:
  explicit NormalEquations(std::size_t blocks);
  ~NormalEquations();
  NormalEquations(NormalEquations&&) noexcept;
  NormalEquations& operator=(NormalEquations&&) noexcept;
  void clear();
  /// Adds ICP rows as written by icp_terms (invalid rows are skipped).
  void add_icp_rows(std::span<const float> rows, std::uint32_t row_count);
  /// Adds ARAP, face and rotation terms at `params`; returns their cost (sum of squares).
  double add_regularisers(const EdGraph& graph, const DeformationParams& params,
                          const SolverParams& weights);
  /// Solves (A + mu diag(A)) delta = -g. Returns false when the solve fails. The matrix is
  /// assembled once after the last add; retries with another mu only change its diagonal.
  bool solve(double mu, std::vector<double>& delta);
  /// The decrease of the cost sum r^2 that the linear model predicts for a step `delta` solved
  /// at damping `mu`: -2 g.delta - delta.A.delta = -g.delta + mu delta.D.delta (>= 0).
  double predicted_decrease(double mu, std::span<const double> delta) const;
  const std::vector<double>& gradient() const { return g_; }  ///< J^T r
  std::size_t block_count() const { return blocks_; }

  /// Adds one residual with its sparse Jacobian: up to 5 (block, 7 values) segments.
  void add_residual(double r, std::span<const std::uint32_t> blocks,
                    std::span<const double> jacobian);

 private:
  double* block(std::uint32_t a, std::uint32_t b);  // a <= b
  std::size_t blocks_;
  std::unordered_map<std::uint64_t, std::size_t> index_;
  std::vector<double> data_;  // 49 per stored block, row-major
  std::vector<std::pair<std::uint32_t, std::uint32_t>> keys_;
  std::vector<double> g_;
  // Assembled by solve(): A's upper triangle with its undamped diagonal kept aside.
  struct Assembled;  // Eigen's sparse matrix, kept out of this header
  std::unique_ptr<Assembled> a_;
  bool assembled_ = false;
  std::vector<double> diag_;
};

/// Cost of the regularisers alone at `params` (for accept / reject).
double regulariser_cost(const EdGraph& graph, const DeformationParams& params,
                        const SolverParams& weights);

}  // namespace semsuper::tracker
