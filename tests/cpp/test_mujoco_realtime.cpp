// Real-time safety of the MuJoCo plant (cpp/include/apfc/sim/mujoco_plant.hpp), checked
// without Python, on a small arm written here in MJCF (two hinges and a slide, with LuGre
// friction on every joint and a payload body):
//
//  1. after construction, MujocoPlant::substep, massMatrix and setPayload perform no heap
//     allocation: malloc and friends are replaced in this program (as in test_realtime.cpp)
//     and count every call while a PD loop runs 2,000 control periods of 10 substeps, with
//     a payload event every 100 periods;
//  2. a payload event changes the mass matrix by exactly what the payload adds: H(m, I, c) -
//     H(0, 0, c) is linear in (m, I), so H(2m, 2I) - H(m, I) = H(m, I) - H(0, 0) (to round-off);
//  3. a bad acceleration (a torque of 1e200) is a divergence: v holds NaN afterwards, and the
//     state is not silently reset by MuJoCo to its initial configuration.
//
// Usage: apfc_test_mujoco_realtime. Exit status 0 when every check passes.
#include <malloc.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "apfc/sim/mujoco_plant.hpp"

// --- counting allocator (see test_realtime.cpp) ------------------------------------------
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
}

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
inline void count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* malloc(size_t n) { count(); return __libc_malloc(n); }
void* calloc(size_t n, size_t size) { count(); return __libc_calloc(n, size); }
void* realloc(void* p, size_t n) { count(); return __libc_realloc(p, n); }
void* memalign(size_t alignment, size_t n) { count(); return __libc_memalign(alignment, n); }
void* aligned_alloc(size_t alignment, size_t n) { count(); return __libc_memalign(alignment, n); }
int posix_memalign(void** out, size_t alignment, size_t n) {
  count();
  *out = __libc_memalign(alignment, n);
  return *out ? 0 : 12;  // ENOMEM
}
void free(void* p) { __libc_free(p); }
}

namespace {

using namespace apfc;

int g_failures = 0;

void check(bool ok, const std::string& what) {
  std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) ++g_failures;
}

class CountAllocations {
 public:
  CountAllocations() {
    g_allocations.store(0);
    g_counting.store(true);
  }
  ~CountAllocations() { g_counting.store(false); }
  long count() const { return g_allocations.load(); }
};

const char* kArm = R"(
<mujoco model="test_arm">
  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" boundmass="0"
            boundinertia="0" autolimits="true"/>
  <option timestep="1e-4" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link1" pos="0 0 0.5">
      <inertial pos="0.2 0 0" mass="3" fullinertia="0.02 0.05 0.05 0 0 0"/>
      <joint name="j1" type="hinge" axis="0 0 1" armature="0.01"/>
      <body name="link2" pos="0.4 0 0">
        <inertial pos="0.15 0 0" mass="2" fullinertia="0.01 0.02 0.02 0 0 0"/>
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <body name="link3" pos="0.3 0 0">
          <inertial pos="0 0 -0.05" mass="1" fullinertia="0.004 0.004 0.001 0 0 0"/>
          <joint name="j3" type="slide" axis="0 0 1"/>
          <body name="payload" pos="0 0 -0.1">
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
)";

std::vector<LuGre> friction() {
  const DirectionalFriction side{0.5, 0.8, 0.05, 0.2};
  return std::vector<LuGre>(3, LuGre(1e4, 100.0, side, side));
}

// A PD law towards a moving set point plus constant gravity help: the state keeps changing
// (sliding and sticking), so the loop exercises every branch of the friction step.
void runLoop(MujocoPlant& plant, int periods, Vector& tau, Vector& q_d) {
  for (int k = 0; k < periods; ++k) {
    const double t = 1e-3 * k;
    q_d[0] = 0.5 * std::sin(2.0 * t);
    q_d[1] = 0.3 * std::sin(3.0 * t);
    q_d[2] = 0.05 * std::sin(1.0 * t);
    tau = 200.0 * (q_d - plant.q()) - 20.0 * plant.v();
    tau[2] -= 9.81 * 2.0;
    for (int s = 0; s < 10; ++s) plant.substep(tau);
    if (k % 10 == 0) {
      volatile double sink = plant.massMatrix()(0, 0);
      (void)sink;
    }
    if (k % 100 == 50) plant.setPayload(0.5 + (k % 300) * 0.01, 0.002, Vector3(0.0, 0.01, -0.02));
  }
}

void checkNoAllocation() {
  MujocoPlant plant(kArm, {"j1", "j2", "j3"}, friction(), 1e-4, "payload");
  Vector tau = Vector::Zero(3), q_d = Vector::Zero(3);
  plant.reset(Vector::Zero(3), Vector::Zero(3));
  runLoop(plant, 10, tau, q_d);  // warm up
  long allocations = 0;
  {
    CountAllocations counter;
    runLoop(plant, 2000, tau, q_d);
    allocations = counter.count();
  }
  check(plant.v().allFinite() && plant.q().allFinite(), "the loop stays finite");
  check(allocations == 0, "MuJoCo plant: 20,000 substeps, 200 mass matrices and 20 payload events "
                          "allocate nothing (" + std::to_string(allocations) + ")");
  // The counter must see allocations, or a zero would prove nothing.
  long seen = 0;
  {
    CountAllocations counter;
    MujocoPlant other(kArm, {"j1", "j2", "j3"}, friction(), 1e-4, "payload");
    seen = counter.count();
  }
  check(seen > 0, "the counter sees the plant's construction allocate (" + std::to_string(seen) + ")");
}

void checkPayloadEventIsLinear() {
  MujocoPlant plant(kArm, {"j1", "j2", "j3"}, {}, 1e-4, "payload");
  const Vector q = (Vector(3) << 0.3, -0.7, 0.08).finished();
  plant.reset(q, Vector::Zero(3));
  const Vector3 c(0.02, -0.01, 0.04);
  const double m = 1.7, I = 0.013;
  plant.setPayload(0.0, 0.0, c);
  const Matrix H0 = plant.massMatrix();
  plant.setPayload(m, I, c);
  const Matrix H1 = plant.massMatrix();
  plant.setPayload(2 * m, 2 * I, c);
  const Matrix H2 = plant.massMatrix();
  const double error = ((H2 - H1) - (H1 - H0)).cwiseAbs().maxCoeff();
  check(error < 1e-12 && (H1 - H0).cwiseAbs().maxCoeff() > 1e-2,
        "a payload event changes H linearly in (m, I) (error " + std::to_string(error) + ")");
  check(plant.q().isApprox(q) && plant.v().isZero(), "a payload event keeps the state");
}

void checkBadAccelerationIsDivergence() {
  MujocoPlant plant(kArm, {"j1", "j2", "j3"}, friction(), 1e-4, "payload");
  const Vector q = (Vector(3) << 0.3, -0.7, 0.08).finished();
  plant.reset(q, Vector::Zero(3));
  plant.substep(Vector::Constant(3, 1e200));
  check(!plant.v().allFinite(), "a bad acceleration leaves NaN in v");
  check(!(plant.q().array() == 0.0).all(),
        "and MuJoCo did not reset the state to its initial configuration (q = 0)");
}

}  // namespace

int main() {
  checkNoAllocation();
  checkPayloadEventIsLinear();
  checkBadAccelerationIsDivergence();
  std::printf("%s\n", g_failures ? "FAILED" : "all checks passed");
  return g_failures ? 1 : 0;
}
