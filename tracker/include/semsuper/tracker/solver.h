// Host side of the solver: the sparse normal equations over the 7 (n + 1) parameters (global
// rigid transform first, then per node q_j, b_j), accumulated in double from the energy terms'
// rows and the graph regularisers (REFERENCE.md section 4), and the Levenberg-Marquardt /
// Adam loop over them (section 5), which sees the terms only through an evaluation callback.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <unordered_map>
#include <utility>
#include <vector>

#include "semsuper/tracker/ed_graph.h"
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/surfel_map.h"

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
  /// Every block's quaternion scaled to unit length (its rotation unchanged).
  void normalise_rotations();
};

/// The coarse space of a two-level preconditioner: block b's 7 parameters move with coarse
/// block `aggregate[b]` through `prolongation` (49 per block, row-major, fine x coarse).
struct CoarseSpace {
  std::vector<std::uint32_t> aggregate;
  std::vector<double> prolongation;
  std::uint32_t count = 0;  ///< coarse blocks
};

/// The graph's nodes grouped by cubes of `cell_m`, each group moving as one rigid body (a
/// translation, a small rotation about the group's centre, and the quaternions' common w);
/// T_g (block 0) is a group of its own. CG with a Jacobi preconditioner alone needs ~90
/// iterations on `lab` because ARAP is a graph Laplacian whose smooth modes Jacobi cannot reach
/// (docs/performance.md); the coarse solve removes them.
/// At most kMaxCoarseGroups groups: larger cubes where `cell_m` would give more.
CoarseSpace coarse_space(const EdGraph& graph, double cell_m);
inline constexpr std::size_t kMaxCoarseGroups = 64;

class LinearSolver;  // tracker/src/linear_solver.h

/// Block-sparse symmetric J^T J (upper blocks) and J^T r, in double.
class NormalEquations {
 public:
  explicit NormalEquations(std::size_t blocks);
  ~NormalEquations();
  NormalEquations(NormalEquations&&) noexcept;
  NormalEquations& operator=(NormalEquations&&) noexcept;
  void clear();
  /// Solver rows in icp_terms' layout: `count` rows of kIcpRowFloats floats.
  struct Rows {
    std::span<const float> rows;
    std::uint32_t count = 0;
  };
  /// Adds solver rows (every term's; invalid rows are skipped). The rows on the same four
  /// nodes are summed as a group, then added to their blocks; from kParallelRows rows in all two
  /// threads share the blocks by block row. The sums do not depend on the threads, bit for bit,
  /// and are add_residual's row by row up to rounding. Throws std::out_of_range for a row
  /// naming a node the system does not have.
  void add_rows(std::span<const Rows> terms);
  void add_rows(std::span<const float> rows, std::uint32_t row_count) {
    const Rows one{rows, row_count};
    add_rows(std::span<const Rows>(&one, 1));
  }
  static constexpr std::uint32_t kParallelRows = 4096;
  /// add_regularisers, then add_rows, the regularisers on the second thread while the first
  /// groups the rows; returns the regularisers' cost.
  double add_terms(std::span<const Rows> terms, const EdGraph& graph,
                   const DeformationParams& params, const SolverParams& weights);
  /// Adds ARAP, face and rotation terms at `params`; returns their cost (sum of squares).
  double add_regularisers(const EdGraph& graph, const DeformationParams& params,
                          const SolverParams& weights);
  /// Solves (A + mu diag(A)) delta = -g. Returns false when the solve fails. The matrix is
  /// assembled once after the last add; retries with another mu only change its diagonal.
  /// The linear solve is set_linear_solver's; from kParallelBlocks stored blocks CG runs on
  /// two threads.
  bool solve(double mu, std::vector<double>& delta);
  static constexpr std::size_t kParallelBlocks = 2048;
  /// Two threads for add_rows, add_terms and solve() where they are large enough (default);
  /// false: one. The sums do not depend on it, except the rounding of CG's products.
  void set_parallel(bool on);
  /// Keeps block `b` where it is: solve() gives it a zero step and decouples it.
  void fix_block(std::uint32_t b);
  void set_cg(double tolerance, std::uint32_t max_iterations);
  /// How solve() solves (solver.linear): CG with a Jacobi, 7x7 block-Jacobi or two-level
  /// preconditioner, or a sparse Cholesky factorisation (direct). Default cg_two_level, which
  /// without a coarse space is Jacobi alone. Kept across clear().
  void set_linear_solver(SolverParams::Linear kind);
  /// The coarse space of cg_two_level (CoarseSpace); an empty space gives Jacobi alone. A
  /// space that does not fit the system is ignored. Kept across clear().
  void set_coarse_space(CoarseSpace space);
  /// The decrease of the cost sum r^2 that the linear model predicts for a step `delta` solved
  /// at damping `mu`: -2 g.delta - delta.A.delta = -g.delta + mu delta.D.delta (>= 0).
  double predicted_decrease(double mu, std::span<const double> delta) const;
  const std::vector<double>& gradient() const { return g_; }  ///< J^T r
  /// Conjugate-gradient iterations of the last solve() (0 for the direct solve).
  std::uint32_t last_iterations() const { return last_iterations_; }
  std::size_t block_count() const { return blocks_; }

  /// Adds one residual with its sparse Jacobian: up to 5 (block, 7 values) segments.
  void add_residual(double r, std::span<const std::uint32_t> blocks,
                    std::span<const double> jacobian);

 private:
  double* block(std::uint32_t a, std::uint32_t b);  // a <= b
  // add_rows' valid rows grouped by their four nodes (rows with the same nodes meet the same
  // blocks): group k is row_order_[group_begin_[k], group_begin_[k + 1]), in row order.
  void group_rows(std::span<const Rows> terms);
  // add_rows, after `first` (if any) has added its residuals.
  void add_rows_after(std::span<const Rows> terms, const std::function<void()>& first);
  // Adds the groups' blocks (a, b) and gradient entries of the block rows a that `part` owns.
  void add_row_part(int part);
  int owner(std::uint32_t a) const { return a < split_ ? 0 : 1; }
  std::size_t blocks_;
  // The stored blocks, in two parts by block row: part 0 rows [0, split_), part 1 the rest, so
  // that two threads add rows without sharing a block.
  struct Part {
    std::unordered_map<std::uint64_t, std::size_t> index;  // beyond kDenseIndexBlocks
    std::vector<double> data;  // kStoredBlock per stored block, row-major, rows padded to 8
    std::vector<std::pair<std::uint32_t, std::uint32_t>> keys;
  };
  Part parts_[2];
  static constexpr std::size_t kStoredBlock = kBlock * 8;
  std::uint32_t split_ = 1;
  std::vector<std::uint64_t> work_;  // per block row: add_rows' work since clear()
  // Where block (a, b) is stored in its part: a blocks x blocks table up to kDenseIndexBlocks
  // (16 MB), the parts' hash maps beyond.
  static constexpr std::size_t kDenseIndexBlocks = 2048;
  std::vector<std::int32_t> dense_;
  std::vector<double> g_;
  std::vector<std::uint32_t> fixed_;
  // Assembled by solve(): the blocks it uses, with their undamped diagonal kept aside.
  struct Assembled;
  std::unique_ptr<Assembled> a_;
  std::vector<const float*> row_order_;
  std::vector<std::uint32_t> group_begin_;
  struct GroupTable;
  std::unique_ptr<GroupTable> groups_;
  bool assembled_ = false;
  std::vector<double> diag_;
  CoarseSpace coarse_;
  SolverParams::Linear linear_ = SolverParams::Linear::cg_two_level;
  std::unique_ptr<LinearSolver> solver_;  // made by solve() from the settings above
  std::uint32_t last_iterations_ = 0;
  bool parallel_ = true;
  double cg_tolerance_ = 1e-5;
  std::uint32_t cg_max_iterations_ = 200;
};

/// One regulariser at one x (FrameResult::terms): its weighted cost and residual count.
struct RegulariserPart {
  const char* name = "";  ///< "arap", "face", "rotation"
  double cost = 0;
  std::uint32_t count = 0;
  bool active = false;  ///< its weight is not 0
};
/// The regularisers at `params` in one pass: their total (for accept / reject) and each one;
/// the parts sum to the total up to rounding.
struct RegulariserCosts {
  double total = 0;
  std::array<RegulariserPart, 3> parts;
};
RegulariserCosts regulariser_costs(const EdGraph& graph, const DeformationParams& params,
                                   const SolverParams& weights);
/// regulariser_costs' total alone.
double regulariser_cost(const EdGraph& graph, const DeformationParams& params,
                        const SolverParams& weights);

// --- the LM / Adam loop --------------------------------------------------------------------

/// One energy term at one linearisation point: its cost, residual count and solver rows.
struct TermEvaluation {
  double cost = 0;
  std::uint32_t count = 0;  ///< residuals with a term (ICP: correspondences)
  std::vector<float> rows;  ///< row_count * kIcpRowFloats, icp_terms' layout (or `in_place`)
  std::uint32_t row_count = 0;
  /// The rows read in place from device memory the host maps (lavapipe, UMA) instead of
  /// copied into `rows`, and what keeps that memory from being reused while they are read.
  std::span<const float> in_place;
  std::shared_ptr<const void> keep;
  std::span<const float> row_data() const { return keep ? in_place : std::span<const float>(rows); }
  /// How a row is known across evaluations (solver.accept same_pairs): by its position (a row
  /// per sample: ICP, flow), by the sample index in float [2] (compact rows, sorted: morph), or
  /// not at all (the whole cost is compared: render).
  enum class RowKey { position, sample, none } key = RowKey::position;
};

/// Every active term at one x (in the tracker's term order), plus the host regularisers.
struct Evaluation {
  std::vector<TermEvaluation> terms;
  double regulariser_cost = 0;
  std::array<RegulariserPart, 3> regulariser_parts;  ///< the same one by one (reports)
  /// Where the regulariser cost enters the sum: after this many terms (default: last). Sums of
  /// doubles depend on their order, and the LM accept test on the sum: the tracker keeps its
  /// historical order (ICP, morph, regularisers, render) so runs stay bit-identical.
  std::size_t regularisers_after = static_cast<std::size_t>(-1);
  double total() const;
  /// terms[k].cost for each term, then regulariser_cost.
  std::vector<double> term_costs() const;
  /// The correspondences that decide whether a frame can be tracked: terms[0]'s count (ICP).
  std::uint32_t correspondences() const { return terms.empty() ? 0 : terms[0].count; }
};

/// The costs of `a` and `b` over the residuals both have (solver.accept same_pairs), each
/// term's rows matched by their RowKey (a term without keys counts whole), plus the
/// regularisers' costs.
std::pair<double, double> same_pair_costs(const Evaluation& a, const Evaluation& b);

/// One LM trial (or Adam step) of a frame: what `semsuper track --trace` prints.
struct SolverTrial {
  std::uint32_t iteration = 0;
  double mu = 0;                      ///< damping of the trial (0 for Adam)
  double cost = 0;                    ///< at the current x
  double trial_cost = 0;              ///< at x + delta
  double predicted_decrease = 0;      ///< of the linear model (LM)
  std::uint32_t correspondences = 0;  ///< at x + delta
  std::uint32_t cg_iterations = 0;
  bool accepted = false;
  /// Each term's cost (the tracker's term order) and last the regularisers', at x and at
  /// x + delta: which term a rejected step made worse (`track --trace`).
  std::vector<double> term_costs, trial_term_costs;
};

/// What the loop did: the solution's evaluation and the trials.
struct SolveOutcome {
  DeformationParams x;
  Evaluation at_solution;
  double cost_before = 0;
  std::uint32_t iterations = 0;
  bool enough_correspondences = true;  ///< false: nothing was solved (too few ICP pairs)
  std::vector<SolverTrial> trials;
  double normal_equations_ms = 0, solve_ms = 0;
};

/// Levenberg-Marquardt (or Adam) over the 7 (n + 1) parameters from identity: builds the normal
/// equations from `evaluate`'s rows and the regularisers, and calls `evaluate` once per trial.
/// `start`: where the frame's solve begins (its size the graph's), else identity.
SolveOutcome solve_deformation(const EdGraph& graph, const SolverParams& params,
                               const std::function<Evaluation(const DeformationParams&)>& evaluate,
                               const DeformationParams* start = nullptr);

/// The start of a frame's solve for solver.warm_start = `share`: that share of the last
/// frame's step per block (its translation scaled, its rotation's angle scaled), identity for
/// nodes the graph gained since.
DeformationParams warm_start(const DeformationParams& last, std::size_t nodes, double share);

}  // namespace semsuper::tracker
