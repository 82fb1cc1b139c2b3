#include "apfc/model/world_recursion.hpp"

#include <algorithm>
#include <string>

namespace apfc {

WorldRecursion::WorldRecursion(const pinocchio::Model& model)
    : ov(static_cast<std::size_t>(model.njoints), pinocchio::Motion::Zero()),
      ow(static_cast<std::size_t>(model.njoints), pinocchio::Motion::Zero()),
      oa(static_cast<std::size_t>(model.njoints), pinocchio::Motion::Zero()),
      of(static_cast<std::size_t>(model.njoints), pinocchio::Force::Zero()),
      oI(static_cast<std::size_t>(model.njoints), pinocchio::Inertia::Zero()),
      subtree_momentum(static_cast<std::size_t>(model.njoints), pinocchio::Force::Zero()),
      subtree_gravity(static_cast<std::size_t>(model.njoints), pinocchio::Force::Zero()),
      body_momentum(static_cast<std::size_t>(model.njoints), pinocchio::Force::Zero()),
      column_rate(static_cast<std::size_t>(model.nv), pinocchio::Motion::Zero()) {}

bool everyJointIsOneOf(const pinocchio::Model& model, std::initializer_list<const char*> kinds) {
  for (int i = 1; i < model.njoints; ++i) {
    const std::string kind = model.joints[static_cast<std::size_t>(i)].shortname();
    if (std::none_of(kinds.begin(), kinds.end(), [&](const char* k) { return kind == k; })) {
      return false;
    }
  }
  return true;
}

bool hasConstantMotionSubspace(const pinocchio::Model& model) {
  return everyJointIsOneOf(
      model, {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
              "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
              "JointModelRevoluteUnboundedUnaligned", "JointModelPX", "JointModelPY",
              "JointModelPZ", "JointModelPrismaticUnaligned", "JointModelHX", "JointModelHY",
              "JointModelHZ", "JointModelHelicalUnaligned", "JointModelTranslation"});
}

namespace {

// kBias: vr = v, ar = 0, so w_k = v_k and the body force is the plain RNEA one.
// kMotionsOnly: the forward motions alone (no inertia, force or torque).
// kKeep: the pass with forces keeps I_k v_k and J_c' for the momentum pass (the same values).
template <bool kBias, bool kMotionsOnly = false, bool kKeep = false>
void worldPass(const pinocchio::Model& model, const pinocchio::Data& data, const VectorCRef& v,
               const VectorCRef& vr, const VectorCRef& ar, WorldRecursion& pass, VectorRef tau) {
  using pinocchio::Force;
  using pinocchio::Inertia;
  using pinocchio::Motion;
  const pinocchio::Data::Matrix6x& J = data.J;
  const std::size_t njoints = model.joints.size();

  // Forward: velocities, reference velocities and accelerations, then each body's force.
  for (std::size_t i = 1; i < njoints; ++i) {
    const std::size_t parent = model.parents[i];
    const int c0 = model.idx_vs[i], c1 = c0 + model.nvs[i];
    Motion& ov = pass.ov[i];
    Motion& ow = pass.ow[i];
    Motion& oa = pass.oa[i];
    if (parent > 0) {
      ov = pass.ov[parent];
      if (!kBias) ow = pass.ow[parent];
      oa = pass.oa[parent];
    } else {
      ov.setZero();
      if (!kBias) ow.setZero();
      oa = -model.gravity;  // gravity as a base acceleration gives D
    }
    // J_i' = v_i x S_i (world frame, v_i including joint i's own motion), as pinocchio's
    // computeCoriolisMatrix and computeJointJacobiansTimeVariation use it.
    for (int c = c0; c < c1; ++c) ov.toVector().noalias() += J.col(c) * v[c];
    for (int c = c0; c < c1; ++c) {
      const Motion S(J.col(c));
      if constexpr (kBias) {
        oa += ov.cross(S) * v[c];
      } else {
        ow.toVector().noalias() += S.toVector() * vr[c];
        oa.toVector().noalias() += S.toVector() * ar[c];
        if constexpr (kKeep) {
          const Motion S_dot = ov.cross(S);
          pass.column_rate[static_cast<std::size_t>(c)] = S_dot;
          oa += S_dot * vr[c];
        } else {
          oa += ov.cross(S) * vr[c];
        }
      }
    }
    if constexpr (kMotionsOnly) continue;
    Inertia& I = pass.oI[i];
    I = data.oMi[i].act(model.inertias[i]);
    Force& f = pass.of[i];
    if constexpr (kBias) {
      f = I * oa + ov.cross(I * ov);
    } else {
      f = I * (oa - ov.cross(ow) * 0.5);
      const Force Iw = I * ow;
      const Force Iv = I * ov;
      if constexpr (kKeep) pass.body_momentum[i] = Iv;
      f.toVector().noalias() += 0.5 * (ov.cross(Iw).toVector() + ow.cross(Iv).toVector());
    }
  }
  if constexpr (kMotionsOnly) return;
  // Backward: accumulate the subtree forces (all in the world frame) and project.
  for (std::size_t i = njoints - 1; i > 0; --i) {
    const Force& f = pass.of[i];
    tau.segment(model.idx_vs[i], model.nvs[i]).noalias() =
        J.middleCols(model.idx_vs[i], model.nvs[i]).transpose() * f.toVector();
    if (model.parents[i] > 0) pass.of[model.parents[i]] += f;
  }
}

}  // namespace

void slotineLiTorque(const pinocchio::Model& model, const pinocchio::Data& data,
                     const VectorCRef& v, const VectorCRef& vr, const VectorCRef& ar,
                     WorldRecursion& pass, VectorRef tau) {
  if (pass.keep_momentum_terms) {
    worldPass<false, false, true>(model, data, v, vr, ar, pass, tau);
  } else {
    worldPass<false>(model, data, v, vr, ar, pass, tau);
  }
  // The rotors: H_R gains diag(armature), as in pinocchio's crba and rnea. Skipped when
  // there is none, so that an arm without armature computes exactly what it did before.
  if (!(model.armature.array() == 0.0).all()) tau.array() += model.armature.array() * ar.array();
}

void slotineLiMotions(const pinocchio::Model& model, const pinocchio::Data& data,
                      const VectorCRef& v, const VectorCRef& vr, const VectorCRef& ar,
                      WorldRecursion& pass) {
  Vector no_torque;  // empty: nothing is written (and nothing allocated)
  worldPass<false, true>(model, data, v, vr, ar, pass, no_torque);
}

void biasTorque(const pinocchio::Model& model, const pinocchio::Data& data, const VectorCRef& v,
                WorldRecursion& pass, VectorRef tau) {
  worldPass<true>(model, data, v, v, v, pass, tau);
}

}  // namespace apfc
