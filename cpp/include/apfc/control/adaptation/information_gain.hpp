// The least-squares gain in information form (docs/method.md §9.5): the same law as
// LeastSquaresGain on x = (m, I, theta_FS), x^' = -P (Y^T S_delta + X^T R eps), but the
// state is Omega = P^-1, with Omega' = X^T R X - lambda_0 rho (Omega - Omega_0) (rho = 1, or
// with composite_forgetting_scaled rho = max_j Omega_jj P0_jj),
// Omega_0 = P_0^-1 = diag(1/gamma_m, 1/gamma_I, 1/Gamma_FS). A row of X touches (m, I) and
// its own joint's eight theta_FS entries, so Omega keeps the arrow shape: a 2 x 2 head,
// a 2 x 8 coupling and an 8 x 8 block per joint, all fixed-size. One block factorization
// per step serves every solve with Omega. Needs composite_friction.
#pragma once

#include <vector>

#include "apfc/control/adaptation/law_step.hpp"
#include "apfc/control/adaptation/options.hpp"
#include "apfc/control/adaptation/parameter_box.hpp"

namespace apfc {

class InformationGain {
 public:
  using Block = Eigen::Matrix<double, 8, 8>;
  using Segment = Eigen::Matrix<double, 8, 1>;
  using Coupling = Eigen::Matrix<double, 8, 2>;  // a joint's coupling to (m, I), transposed

  // Throws std::invalid_argument naming composite_forgetting (or
  // composite_friction_forgetting) if it is negative or not finite. The other
  // gains are those of AdaptiveGains, checked by the caller. Sized (about 100 nv doubles)
  // only when `active`.
  InformationGain(const AdaptiveGains& gains, double dt, bool active);
  bool active() const { return active_; }
  // One step of x (then the caller clips onto the box).
  void step(const LawInputs& in, const LeakageTerm& leakage, const ParameterBox& box,
            AdaptiveEstimates& x);
  // 1/2 x~^T Omega x~ for x = (m, I, theta_FS), over the adapted entries (P_0 > 0).
  double lyapunov(const AdaptiveEstimates& truth, const AdaptiveEstimates& x) const;
  void reset();
  // A payload change ((9.5d)): Omega's head back to Omega_0's, its coupling to 0, the
  // blocks kept; x is not touched. Allocates nothing.
  void restartPayload();
  // Omega as a dense N x N matrix, N = 2 + 8 nv (allocates: for tests, not the step).
  Matrix information() const;

 private:
  // Omega's arrow at the step's end: forgetting toward Omega_0, then the rows' data.
  void accumulate(const LawInputs& in);
  void forget();
  // The block factorization of Omega: D_i = L_i diag(d_i) L_i^T, M_i = D_i^-1 B_i^T and the
  // 2 x 2 Schur complement's inverse.
  void factor();
  // b <- Omega^-1 b with the last factorization.
  void solveInPlace(Vector& b) const;
  // out = P e_j = Omega^-1 e_j (the projection's): e_j touches one block (or the head), so
  // this costs about 16 nv and one pair's substitutions.
  void column(Eigen::Index j, Vector& out) const;
  // rho = max_j Omega_jj P0_jj over the adapted entries (>= 1, as Omega >= Omega_0).
  double informationRatio() const;

  bool active_;
  Eigen::Index nv_ = 0;
  double gamma_m_, gamma_I_;
  Matrix Gamma_FS_, Gamma_FD_;
  double dt_;
  double forget_share_ = 0.0;  // 1 - exp(-lambda_0 dt)
  double forgetting_ = 0.0;    // lambda_0
  bool scaled_forgetting_ = false;
  // lambda_F of theta_FS's blocks (composite_friction_forgetting), and whether it differs
  // from lambda_0: then the head forgets at lambda_0 rho and the blocks at lambda_F rho.
  double friction_forgetting_ = 0.0;
  bool separated_ = false;
  // Omega = c [A B; B^T diag(D_i)]: A (2 x 2), B_i^T (8 x 2) and D_i (8 x 8) per joint; A
  // and D_i are held on their lower triangles; c = scale_ carries the forgetting's decay and
  // is folded back into the arrow once it falls below kRescaleBelow.
  static constexpr double kRescaleBelow = 1e-50;
  double scale_ = 1.0;
  Eigen::Matrix2d head_;
  std::vector<Coupling> coupling_;
  std::vector<Block> blocks_;
  // Omega_0 and the adapted entries (1, else 0: a frozen entry's row of X is dropped, its
  // Omega_jj is 1 and its step 0), flattened as x.
  Vector information_start_, adapted_;
  bool all_adapted_ = true;  // no frozen entry: the rows need no masking
  Vector gain_start_;        // P_0's diagonal (0 for a frozen entry), flattened as x
  // The factorization: each D_i = L_i diag(d_i) L_i^T (unit lower L_i), two joints at a
  // time in the two lanes of an Eigen::Array2d (joints 2p and 2p + 1 in pair p; an odd last
  // lane holds the identity), so that every operation of the factorization and of its
  // substitutions is one packed operation for two blocks; M_i = D_i^-1 B_i^T and the inverse
  // of the 2 x 2 Schur complement A - sum B_i M_i.
  struct PairFactor {
    Eigen::Array2d lower[8][8];       // [r][c], r > c: L(r, c) of the two blocks
    Eigen::Array2d inverse_pivot[8];  // 1 / d_k
  };
  std::vector<PairFactor> pairs_;
  Block identity_;  // the odd last lane's block
  std::vector<Coupling> solved_coupling_;
  Eigen::Matrix2d schur_inverse_;
  // x, x at the step's start, the tracking gradient then P g, the rows' right-hand side,
  // P e_j of the projection.
  Vector linear_, linear_k_, solved_, column_;
  mutable Vector lyapunov_error_, lyapunov_estimate_;  // lyapunov()'s workspace
};

}  // namespace apfc
