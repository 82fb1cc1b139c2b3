#include "apfc/control/adaptation/information_gain.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "apfc/control/controller.hpp"

namespace apfc {

namespace {

using Block = InformationGain::Block;
using Segment = InformationGain::Segment;

using Lanes = Eigen::Array2d;  // one entry of two joints' blocks (pair p: joints 2p, 2p + 1)

// The steps below are templates on the pivot k, so that every loop has constant bounds and
// unrolls into straight-line packed operations on the pair's two blocks.

// Pivot k of the right-looking LDL^T: d_k, L(r, k) = a_rk / d_k, a_rc -= L(r, k) a_ck (r >= c > k).
template <int k, class Factor>
inline void eliminate(Factor& f) {
  const Lanes scale = f.lower[k][k].inverse();
  f.inverse_pivot[k] = scale;
  Lanes column[8];
  for (int r = k + 1; r < 8; ++r) column[r] = f.lower[r][k] * scale;
  for (int c = k + 1; c < 8; ++c) {
    const Lanes a_ck = f.lower[c][k];  // d_k L(c, k)
    for (int r = c; r < 8; ++r) f.lower[r][c] -= column[r] * a_ck;
  }
  for (int r = k + 1; r < 8; ++r) f.lower[r][k] = column[r];
}

template <class Factor, int... k>
inline void factorPair(Factor& f, std::integer_sequence<int, k...>) {
  (eliminate<k>(f), ...);
}

// z <- L^-1 z, column k of the unit lower substitution.
template <int k, class Factor>
inline void forward(const Factor& f, Lanes (&z)[8]) {
  for (int r = k + 1; r < 8; ++r) z[r] -= f.lower[r][k] * z[k];
}

// z <- L^-T z, row 7 - j of the unit upper substitution (k = 7 - j).
template <int j, class Factor>
inline void backward(const Factor& f, Lanes (&z)[8]) {
  constexpr int k = 7 - j;
  for (int r = 0; r < k; ++r) z[r] -= f.lower[k][r] * z[k];
}

template <class Factor, int... k>
inline void substitute(const Factor& f, Lanes (&z)[8], std::integer_sequence<int, k...>) {
  (forward<k>(f, z), ...);
  for (int r = 0; r < 8; ++r) z[r] *= f.inverse_pivot[r];
  (backward<k>(f, z), ...);
}

// z <- D^-1 z for the two blocks of a pair, D = L diag(d) L^T: the unit lower substitution,
// the pivots, the unit upper one (L^T), each step one packed operation for both blocks.
template <class Factor>
inline void substitute(const Factor& f, Lanes (&z)[8]) {
  substitute(f, z, std::make_integer_sequence<int, 7>{});
}

}  // namespace

InformationGain::InformationGain(const AdaptiveGains& gains, double dt, bool active)
    : active_(active),
      gamma_m_(gains.gamma_m),
      gamma_I_(gains.gamma_I),
      Gamma_FS_(gains.Gamma_FS),
      Gamma_FD_(gains.Gamma_FD),
      dt_(dt) {
  checkGain(gains.gain.composite_forgetting, "composite_forgetting", false);
  forgetting_ = gains.gain.composite_forgetting;
  scaled_forgetting_ = gains.gain.composite_forgetting_scaled;
  forget_share_ = -std::expm1(-forgetting_ * dt);
  if (gains.gain.composite_friction_forgetting) {
    const double friction = *gains.gain.composite_friction_forgetting;
    checkGain(friction, "composite_friction_forgetting", false);
    separated_ = friction != forgetting_;
    friction_forgetting_ = friction;
  }
  nv_ = active ? gains.Gamma_FS.rows() : 0;
  const Eigen::Index N = active ? 2 + 8 * nv_ : 0;
  coupling_.assign(nv_, Coupling::Zero());
  solved_coupling_.assign(nv_, Coupling::Zero());
  blocks_.assign(nv_, Block::Zero());
  // Eigen's arrays are not zeroed by their default constructor (GCC's -Wmaybe-uninitialized
  // under APFC_WERROR): the pairs start from an explicit zero.
  PairFactor zero;
  for (auto& row : zero.lower) {
    for (Eigen::Array2d& entry : row) entry.setZero();
  }
  for (Eigen::Array2d& pivot : zero.inverse_pivot) pivot.setZero();
  pairs_.assign((nv_ + 1) / 2, zero);
  identity_ = Block::Identity();
  information_start_ = adapted_ = gain_start_ = Vector::Zero(N);
  linear_ = linear_k_ = solved_ = column_ = Vector::Zero(N);
  lyapunov_error_ = lyapunov_estimate_ = Vector::Zero(N);
  if (active) {
    // Omega_0 = P_0^-1; a frozen entry (P_0 = 0) keeps Omega_jj = 1, out of every row.
    gain_start_[0] = gains.gamma_m;
    gain_start_[1] = gains.gamma_I;
    for (Eigen::Index i = 0; i < nv_; ++i)
      gain_start_.segment<8>(2 + 8 * i) = gains.Gamma_FS.row(i);
    for (Eigen::Index j = 0; j < N; ++j) {
      const bool adapted = gain_start_[j] > 0.0;
      adapted_[j] = adapted ? 1.0 : 0.0;
      information_start_[j] = adapted ? 1.0 / gain_start_[j] : 1.0;
      if (!adapted) gain_start_[j] = 0.0;
    }
    all_adapted_ = adapted_.minCoeff() > 0.0;
  }
  reset();
}

void InformationGain::reset() {
  if (!active_) return;
  scale_ = 1.0;
  head_ = information_start_.head<2>().asDiagonal();
  for (Eigen::Index i = 0; i < nv_; ++i) {
    coupling_[i].setZero();
    blocks_[i] = information_start_.segment<8>(2 + 8 * i).asDiagonal();
  }
  factor();
}

void InformationGain::restartPayload() {
  if (!active_) return;
  // Omega = c [A B; B^T D]: the head A = Omega_0's / c and B = 0 ((9.5d)); the next step's
  // factor() sees the new arrow.
  head_ = (information_start_.head<2>() / scale_).asDiagonal();
  for (Coupling& coupling : coupling_) coupling.setZero();
}

double InformationGain::informationRatio() const {
  double stored = head_.diagonal().cwiseProduct(gain_start_.head<2>()).maxCoeff();
  for (Eigen::Index i = 0; i < nv_; ++i) {
    stored = std::max(
        stored, blocks_[i].diagonal().cwiseProduct(gain_start_.segment<8>(2 + 8 * i)).maxCoeff());
  }
  return std::max(1.0, scale_ * stored);
}

void InformationGain::forget() {
  // Forgetting toward Omega_0, Omega <- (1 - s) Omega + s Omega_0 (docs/method.md §9.5): it
  // keeps the arrow shape, and Omega >= Omega_0. s = 1 - exp(-lambda_0 rho dt): rho = 1, or
  // (scaled) rho = max_j Omega_jj P0_jj, the covariance form's rate lambda_0 Omega P_0 on
  // the most informed coordinate ((9.5b)). Omega = c Omega~ with Omega~ stored: the
  // forgetting's (1 - s) goes into c alone, and s Omega_0 into Omega~ divided by the new c
  // (no pass over the blocks).
  const double rho = scaled_forgetting_ ? informationRatio() : 1.0;
  if (separated_) {
    // Time-scale separation ((9.5c)): the head (m, I) at s_0 = 1 - exp(-lambda_0 rho dt),
    // theta_FS's blocks at s_F = 1 - exp(-lambda_F rho dt). With K = diag(k_0 I_2, k_F I),
    // k^2 = 1 - s: Omega <- K Omega K + (I - K^2) Omega_0, which keeps Omega >= Omega_0 and
    // positive definite (a congruence plus a diagonal >= 0). c carries the blocks'
    // (1 - s_F); the head's and the coupling's remainders go into Omega~ (4 + 16 nv
    // products).
    const double share = -std::expm1(-forgetting_ * rho * dt_);
    const double friction_share = -std::expm1(-friction_forgetting_ * rho * dt_);
    scale_ *= 1.0 - friction_share;
    const double head_keep = (1.0 - share) / (1.0 - friction_share);
    head_ *= head_keep;
    head_.diagonal() += (share / scale_) * information_start_.head<2>();
    const double coupling_keep = std::sqrt(head_keep);
    const double start = friction_share / scale_;
    for (Eigen::Index i = 0; i < nv_; ++i) {
      coupling_[i] *= coupling_keep;
      blocks_[i].diagonal() += start * information_start_.segment<8>(2 + 8 * i);
    }
    return;
  }
  const double share = scaled_forgetting_ ? -std::expm1(-forgetting_ * rho * dt_) : forget_share_;
  if (share > 0.0) {
    scale_ *= 1.0 - share;
    const double start = share / scale_;
    head_.diagonal() += start * information_start_.head<2>();
    for (Eigen::Index i = 0; i < nv_; ++i) {
      blocks_[i].diagonal() += start * information_start_.segment<8>(2 + 8 * i);
    }
  }
}

void InformationGain::accumulate(const LawInputs& in) {
  // Forgetting first, then the rows' data X^T R X dt (docs/method.md §9.5): both keep the
  // arrow shape, and Omega >= Omega_0; the data go into Omega~ divided by c.
  forget();
  const double unscale = 1.0 / scale_;
  for (Eigen::Index i = 0; i < nv_; ++i) {
    const double r = in.row_weight[i];
    if (!(r > 0.0)) continue;  // a gated row
    const double weight = r * dt_ * unscale;
    const Eigen::Index block = 2 + 8 * i;
    // Z's rows (W's without the instrument): Omega stays symmetric, and positive ((9.5e)).
    Eigen::Vector2d w = in.Z.row(i).transpose();
    Segment phi = in.phi.row(i).transpose();
    if (!all_adapted_) {  // a frozen entry is out of every row
      w.array() *= adapted_.head<2>().array();
      phi.array() *= adapted_.segment<8>(block).array();
    }
    // Full outer products (fixed-size, vectorized); only the lower triangles of the head
    // and the blocks are read, so Omega is exactly symmetric as read.
    head_.noalias() += (weight * w) * w.transpose();
    coupling_[i].noalias() += (weight * phi) * w.transpose();
    blocks_[i].noalias() += (weight * phi) * phi.transpose();
  }
  // c falls by (1 - s) a step: folded back into Omega~ long before Omega~ could overflow
  // (Omega~ = Omega / c), which changes only the rounding.
  if (scale_ < kRescaleBelow) {
    head_ *= scale_;
    for (Eigen::Index i = 0; i < nv_; ++i) {
      coupling_[i] *= scale_;
      blocks_[i] *= scale_;
    }
    scale_ = 1.0;
  }
}

void InformationGain::factor() {
  // D_i = L_i diag(d_i) L_i^T by the right-looking LDL^T on the lower triangle, two blocks
  // per pair in the lanes (an odd last lane factors the identity), the pairs inner so that
  // their divisions and substitutions overlap; then M_i = D_i^-1 B_i^T (two substitutions)
  // and the 2 x 2 Schur complement A - sum B_i M_i, inverted in closed form (it is positive
  // definite, as Omega is).
  const Eigen::Index pairs = static_cast<Eigen::Index>(pairs_.size());
  for (Eigen::Index p = 0; p < pairs; ++p) {
    const Block& first = blocks_[2 * p];
    const bool second = 2 * p + 1 < nv_;
    const Block& other = second ? blocks_[2 * p + 1] : identity_;
    PairFactor& f = pairs_[p];
    for (int c = 0; c < 8; ++c) {
      for (int r = c; r < 8; ++r) f.lower[r][c] = Lanes(first(r, c), other(r, c));
    }
    factorPair(f, std::make_integer_sequence<int, 8>{});
  }
  double a = head_(0, 0), b = head_(1, 0), d = head_(1, 1);  // A's lower triangle
  for (Eigen::Index p = 0; p < pairs; ++p) {
    const bool second = 2 * p + 1 < nv_;
    // Lane 1 of an odd last pair substitutes joint 2p's values again through the identity
    // (finite, and dropped), so that the gather has no branch.
    const Coupling& B0 = coupling_[2 * p];
    const Coupling& B1 = coupling_[second ? 2 * p + 1 : 2 * p];
    Lanes z0[8], z1[8];  // M's columns (m, I), both joints
    for (int r = 0; r < 8; ++r) {
      z0[r] = Lanes(B0(r, 0), B1(r, 0));
      z1[r] = Lanes(B0(r, 1), B1(r, 1));
    }
    substitute(pairs_[p], z0);
    substitute(pairs_[p], z1);
    for (int lane = 0; lane < 2; ++lane) {
      if (lane == 1 && !second) break;
      const Eigen::Index i = 2 * p + lane;
      Coupling& M = solved_coupling_[i];
      for (int r = 0; r < 8; ++r) {
        M(r, 0) = z0[r][lane];
        M(r, 1) = z1[r][lane];
      }
      const Coupling& B = coupling_[i];
      a -= B.col(0).dot(M.col(0));
      b -= B.col(1).dot(M.col(0));
      d -= B.col(1).dot(M.col(1));
    }
  }
  const double det = a * d - b * b;
  schur_inverse_ << d / det, -b / det, -b / det, a / det;
}

void InformationGain::solveInPlace(Vector& b) const {
  // [A B; B^T D] y = b with D block diagonal: the head from the Schur complement,
  // (A - sum B_i M_i) y_h = b_h - sum M_i^T b_i, then y_i = D_i^-1 b_i - M_i y_h.
  Eigen::Vector2d head = b.head<2>();
  for (Eigen::Index i = 0; i < nv_; ++i) {
    head.noalias() -= solved_coupling_[i].transpose() * b.segment<8>(2 + 8 * i);
  }
  const Eigen::Vector2d y = schur_inverse_ * head;
  const Eigen::Index pairs = static_cast<Eigen::Index>(pairs_.size());
  for (Eigen::Index p = 0; p < pairs; ++p) {
    const bool second = 2 * p + 1 < nv_;
    const Eigen::Index first = 2 + 16 * p;
    const Eigen::Index other = second ? first + 8 : first;  // an odd last lane: dropped
    Lanes z[8];
    for (int r = 0; r < 8; ++r) z[r] = Lanes(b[first + r], b[other + r]);
    substitute(pairs_[p], z);
    auto out = b.segment<8>(first);
    for (int r = 0; r < 8; ++r) out[r] = z[r][0];
    out.noalias() -= solved_coupling_[2 * p] * y;
    if (second) {
      auto out1 = b.segment<8>(first + 8);
      for (int r = 0; r < 8; ++r) out1[r] = z[r][1];
      out1.noalias() -= solved_coupling_[2 * p + 1] * y;
    }
  }
  b.head<2>() = y;
}

void InformationGain::column(Eigen::Index j, Vector& out) const {
  // Omega^-1 e_j by the block solve with b = e_j: for j at entry l of joint i's block, the
  // head is -S^-1 M_i^T e_l, y_k = -M_k y_h and y_i adds D_i^-1 e_l (one pair's substitution).
  const Eigen::Index owner = j < 2 ? -1 : (j - 2) / 8;
  const int entry = owner < 0 ? 0 : static_cast<int>((j - 2) % 8);
  const Eigen::Vector2d head =
      owner < 0
          ? Eigen::Vector2d(schur_inverse_.col(j))
          : Eigen::Vector2d(-(schur_inverse_ * solved_coupling_[owner].row(entry).transpose()));
  out.head<2>() = head;
  for (Eigen::Index k = 0; k < nv_; ++k) {
    out.segment<8>(2 + 8 * k).noalias() = -(solved_coupling_[k] * head);
  }
  if (owner >= 0) {
    const int lane = static_cast<int>(owner % 2);
    Lanes z[8];
    for (int r = 0; r < 8; ++r) z[r] = Lanes::Zero();
    z[entry][lane] = 1.0;
    substitute(pairs_[owner / 2], z);
    for (int r = 0; r < 8; ++r) out[2 + 8 * owner + r] += z[r][lane];
  }
}

void InformationGain::step(const LawInputs& in, const LeakageTerm& leakage, const ParameterBox& box,
                           AdaptiveEstimates& x) {
  // The least-squares law of docs/method.md §9.5 in information form, one solve a step
  // ((9.5a)): the leakage (diagonal gains) and theta_FD's law, then Omega_{k+1} =
  // (1 - s) Omega_k + s Omega_0 + X^T R X dt, factored once, and
  // x -= Omega_{k+1}^-1 (dt g + X^T R dt e), e = eps + X (x - x_k). With s = 0 this is the
  // covariance form's step (the tracking term with P_k, then the rows' recursive least
  // squares) by the matrix inversion lemma; then the projection in Omega_{k+1}'s metric.
  const Eigen::Index n = nv_;
  const Vector& S_delta = in.S_delta;
  x.writeLinear(linear_);
  // -sigma gamma (x_k - x_0), scaled by |S_delta| (e-modification); without it x~ = x_k and
  // e = eps.
  const bool leak = leakage.active();
  if (leak) {
    linear_k_ = linear_;
    leakage.stepLinear(dt_, gamma_m_, gamma_I_, Gamma_FS_, S_delta, linear_k_, linear_);
  }
  for (Eigen::Index i = 0; i < n; ++i) stepDynamicFriction(i, in, Gamma_FD_, leakage, dt_, x);
  accumulate(in);
  factor();
  // dt g + X^T R dt e over the rows that count (a gated row, r_i = 0, adds nothing to the
  // second term), divided by c: Omega^-1 = Omega~^-1 / c.
  const double unscale = 1.0 / scale_;
  const double step_size = dt_ * unscale;
  solved_[0] = step_size * S_delta.dot(in.Y_m);
  solved_[1] = step_size * S_delta.dot(in.Y_I);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index block = 2 + 8 * i;
    const auto phi = in.phi.row(i);
    const double r = in.row_weight[i];
    double weight = 0.0;
    if (r > 0.0) {
      const double e =
          !leak
              ? in.eps[i]
              : in.eps[i] + in.W(i, 0) * (linear_[0] - linear_k_[0]) +
                    in.W(i, 1) * (linear_[1] - linear_k_[1]) +
                    phi.dot((linear_.segment<8>(block) - linear_k_.segment<8>(block)).transpose());
      weight = r * step_size * e;
      solved_[0] += weight * in.Z(i, 0);  // Z^T R e: the instrument's ((9.5e))
      solved_[1] += weight * in.Z(i, 1);
    }
    solved_.segment<8>(block) =
        (step_size * S_delta[i]) * in.xi_FS.row(i).transpose() + weight * phi.transpose();
  }
  if (!all_adapted_) solved_.array() *= adapted_.array();
  solveInPlace(solved_);
  linear_ -= solved_;
  // Projection in Omega^-1's metric onto each crossed face x_j = b, x -= P e_j (x_j - b) /
  // P_jj, two sweeps (the caller clips what is left): as ParameterBox::projectInMetric,
  // with P e_j from the factorization.
  if (box.active()) {
    const Vector& lower = box.linearLower();
    const Vector& upper = box.linearUpper();
    for (int sweep = 0; sweep < 2; ++sweep) {
      bool projected = false;
      for (Eigen::Index j = 0; j < linear_.size(); ++j) {
        const double value = linear_[j];
        if (value >= lower[j] && value <= upper[j]) continue;  // inside (a NaN fails both)
        // x_j minus its clip onto [lo, hi]; a NaN projects nothing, as in the covariance form.
        const double excess = value - std::min(std::max(value, lower[j]), upper[j]);
        if (!(std::abs(excess) > 0.0) || !(adapted_[j] > 0.0)) continue;
        column(j, column_);
        if (!(column_[j] > 0.0)) continue;
        linear_ -= column_ * (excess / column_[j]);
        projected = true;
      }
      if (!projected) break;  // x is unchanged: a second sweep would find the same
    }
  }
  x.readLinear(linear_);
}

double InformationGain::lyapunov(const AdaptiveEstimates& truth, const AdaptiveEstimates& x) const {
  // 1/2 x~^T Omega x~ on the adapted entries of x = (m, I, theta_FS), over the arrow:
  // the head, twice the coupling, and each joint's block.
  if (!active_) return 0.0;
  Vector& error = lyapunov_error_;
  truth.writeLinear(error);
  x.writeLinear(lyapunov_estimate_);
  error = (error - lyapunov_estimate_).cwiseProduct(adapted_);
  const Eigen::Vector2d head = error.head<2>();
  double V = 0.5 * head.dot(head_.selfadjointView<Eigen::Lower>() * head);
  for (Eigen::Index i = 0; i < nv_; ++i) {
    const Segment e = error.segment<8>(2 + 8 * i);
    V += e.dot(coupling_[i] * head) + 0.5 * e.dot(blocks_[i].selfadjointView<Eigen::Lower>() * e);
  }
  return scale_ * V;
}

Matrix InformationGain::information() const {
  const Eigen::Index N = 2 + 8 * nv_;
  Matrix omega = Matrix::Zero(N, N);
  if (!active_) return omega;
  omega.topLeftCorner<2, 2>() = head_.selfadjointView<Eigen::Lower>();
  for (Eigen::Index i = 0; i < nv_; ++i) {
    omega.block<8, 2>(2 + 8 * i, 0) = coupling_[i];
    omega.block<2, 8>(0, 2 + 8 * i) = coupling_[i].transpose();
    omega.block<8, 8>(2 + 8 * i, 2 + 8 * i) = blocks_[i].selfadjointView<Eigen::Lower>();
  }
  return scale_ * omega;
}

}  // namespace apfc
