/* Pinocchio C++ side of `python -m bench` (bench/pinocchio.py compiles it once and caches the binary).
 *
 * One binary for every robot: the model is read at run time from a model file written by
 * bench/pinocchio.py from the robot file (not from a URDF), built the way
 * the robot's joints with Pinocchio's own joint types (RX/RY/RZ, PX/PY/PZ for aligned axes, unaligned
 * otherwise, as Pinocchio's URDF parser chooses), each link's inertia in its joint frame
 * (appendBodyToJoint), an operational frame "tool"; cobot_casadi/analysis/reference_pinocchio.py
 * builds the same model in Python.
 *
 * Usage:
 *   pinocchio_harness MODEL INPUTS list
 *   pinocchio_harness MODEL INPUTS dump                       "out <fn> <quantity> v0 v1 ..." at the base inputs
 *   pinocchio_harness MODEL INPUTS time R TARGET_MS WARMUP_MS [CPU|-1] [fn ...]
 *   pinocchio_harness MODEL INPUTS count K [fn ...]           callgrind client requests around K calls
 *
 * The benchmarked functions carry our suffixes (fk, fk_jac, mass, gravity, coriolis,
 * inverse_dynamics, forward_dynamics and the derivatives) and wrap these Pinocchio calls, nothing else:
 *   fk                forwardKinematics + updateFramePlacement(tool)
 *   fk_jac            forwardKinematics + computeJointJacobians + getFrameJacobian(tool, LOCAL_WORLD_ALIGNED)
 *   mass              crba            (fills the upper triangle only)
 *   gravity           computeGeneralizedGravity
 *   coriolis          computeCoriolisMatrix
 *   inverse_dynamics  rnea
 *   forward_dynamics  aba
 *   inverse_dynamics_derivatives  computeRNEADerivatives  (dtau_dq, dtau_dv; it also fills M = dtau/da)
 *   forward_dynamics_derivatives  computeABADerivatives   (ddq, ddq_dq, ddq_dv, Minv = dqdd/du)
 *   plant_rk4_jacobian  A = d(q+, v+)/d(q, v), B = d(q+, v+)/du of one RK4 step of ddq = aba(q, v, u)
 *                     (u held; gcomp = 1 adds g(q) at every stage), as a Pinocchio user writes it:
 *                     computeABADerivatives at each of the four stages (and, when gcomp != 0,
 *                     computeGeneralizedGravity + computeGeneralizedGravityDerivatives), the stage
 *                     Jacobians K_i = A_i (I + c_i dt K_(i-1)) with A_i = [0 I; ddq_dq ddq_dv] applied
 *                     blockwise (Eigen products in preallocated matrices), Phi = I + dt/6 (K1 + 2K2 + 2K3 + K4)
 * Each is an extern "C" noinline function pinbench_<fn> so that callgrind sees one callee per
 * algorithm. The loop around them is the C harness's (bench/harness_template.c): inputs perturbed
 * before every call (base + t * scale, 16 offsets of at most 1e-4), one output entry per call
 * accumulated into a volatile sink, calibrated N, warm-up, round-robin repeats. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <sched.h>
#include <time.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba-derivatives.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea-derivatives.hpp"
#include "pinocchio/algorithm/rnea.hpp"

#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define BENCH_HAVE_CALLGRIND_H 1
#endif
#endif
#ifndef BENCH_HAVE_CALLGRIND_H
#define BENCH_HAVE_CALLGRIND_H 0
#define CALLGRIND_ZERO_STATS
#define CALLGRIND_DUMP_STATS_AT(s) ((void)(s))
#endif

namespace pin = pinocchio;
using Vec = Eigen::VectorXd;

volatile double bench_sink;

static const double bench_pert[16] = {
    0.0,     1e-4,  -1e-4, 5e-5,  -5e-5, 2.5e-5, -2.5e-5, 7.5e-5,
    -7.5e-5, 1e-5,  -1e-5, 3e-5,  -3e-5, 6e-5,   -6e-5,   9e-5,
};

/* ---- the model ------------------------------------------------------------------------------ */

struct Bench {
  pin::Model model;
  pin::Data *data = nullptr;
  pin::FrameIndex tool = 0;
  int n = 0;
};

static Bench B;

/* Model file (bench/pinocchio.py: model_file_text), every pose as R (9 numbers, row-major) then p (3):
 *   gravity gx gy gz                                      (world axes)
 *   tool R p                                              (tool frame in the last joint frame)
 *   joint kind ax ay az R p mass cx cy cz Ixx Iyy Izz Ixy Ixz Iyz armature
 *       (one line per joint: kind 0 revolute, 1 prismatic; R p = placement in the parent joint frame,
 *        the base transform folded into the first; the link inertia in the joint frame) */
static pin::SE3 pose(const double *v) {
  Eigen::Matrix3d R;
  R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  return pin::SE3(R, Eigen::Vector3d(v[9], v[10], v[11]));
}

/* Pinocchio's own choice for an axis, as its URDF parser makes it: RX/RY/RZ when aligned, else unaligned */
static pin::JointIndex add_joint(pin::Model &model, pin::JointIndex parent, int kind, const Eigen::Vector3d &axis,
                                 const pin::SE3 &placement, const std::string &name) {
  for (int k = 0; k < 3; ++k) {
    if (axis == Eigen::Vector3d::Unit(k)) {
      if (kind == 0) {
        if (k == 0) return model.addJoint(parent, pin::JointModelRX(), placement, name);
        if (k == 1) return model.addJoint(parent, pin::JointModelRY(), placement, name);
        return model.addJoint(parent, pin::JointModelRZ(), placement, name);
      }
      if (k == 0) return model.addJoint(parent, pin::JointModelPX(), placement, name);
      if (k == 1) return model.addJoint(parent, pin::JointModelPY(), placement, name);
      return model.addJoint(parent, pin::JointModelPZ(), placement, name);
    }
  }
  if (kind == 0) return model.addJoint(parent, pin::JointModelRevoluteUnaligned(axis), placement, name);
  return model.addJoint(parent, pin::JointModelPrismaticUnaligned(axis), placement, name);
}

static void load_model(const char *path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(std::string("cannot read model file ") + path);
  std::string key;
  double g[3] = {0, 0, -9.81}, tool[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  std::vector<std::vector<double>> joints;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    if (!(ls >> key) || key[0] == '#') continue;
    if (key == "gravity") ls >> g[0] >> g[1] >> g[2];
    else if (key == "tool") for (double &x : tool) ls >> x;
    else if (key == "joint") {
      std::vector<double> j(27);
      for (double &x : j) ls >> x;
      joints.push_back(j);
    } else throw std::runtime_error("unknown model line: " + line);
    if (ls.fail()) throw std::runtime_error("bad model line: " + line);
  }
  pin::Model &model = B.model;
  pin::JointIndex parent = 0;
  for (size_t i = 0; i < joints.size(); ++i) {
    const std::vector<double> &j = joints[i];
    const pin::JointIndex id = add_joint(model, parent, (int)j[0], Eigen::Vector3d(j[1], j[2], j[3]), pose(&j[4]),
                                         "joint" + std::to_string(i + 1));
    Eigen::Matrix3d I;
    I << j[20], j[23], j[24], j[23], j[21], j[25], j[24], j[25], j[22];
    model.appendBodyToJoint(id, pin::Inertia(j[16], Eigen::Vector3d(j[17], j[18], j[19]), I), pin::SE3::Identity());
    parent = id;
  }
  for (size_t i = 0; i < joints.size(); ++i) model.armature[(Eigen::Index)i] = joints[i][26]; /* crba, rnea, aba add it */
  B.tool = model.addFrame(pin::Frame("tool", parent, pose(tool), pin::FrameType::OP_FRAME));
  model.gravity = pin::Motion(Eigen::Vector3d(g[0], g[1], g[2]), Eigen::Vector3d::Zero());
  B.data = new pin::Data(model);
  B.n = (int)model.nv;
}

/* ---- the benchmarked calls ------------------------------------------------------------------ */

static pin::Data::Matrix6x J_tool; /* getFrameJacobian's output */

/* The RK4 step's Jacobian: preallocated work (sized by load_inputs) */
struct Rk4 {
  Eigen::MatrixXd K, Ku, Kn, Kun, Asum, Bsum, A, Bm, Dq, dg;
  Vec xq, xv, fq, fv, uc;
};
static Rk4 W;

typedef const double *Scalars; /* dt, gcomp (plant_rk4_jacobian only) */

extern "C" {
__attribute__((noinline)) void pinbench_fk(const Vec &q, const Vec &, const Vec &, Scalars) {
  pin::forwardKinematics(B.model, *B.data, q);
  pin::updateFramePlacement(B.model, *B.data, B.tool);
}
__attribute__((noinline)) void pinbench_fk_jac(const Vec &q, const Vec &, const Vec &, Scalars) {
  pin::forwardKinematics(B.model, *B.data, q);
  pin::computeJointJacobians(B.model, *B.data);
  pin::getFrameJacobian(B.model, *B.data, B.tool, pin::LOCAL_WORLD_ALIGNED, J_tool); /* also sets oMf[tool] */
}
__attribute__((noinline)) void pinbench_mass(const Vec &q, const Vec &, const Vec &, Scalars) { pin::crba(B.model, *B.data, q); }
__attribute__((noinline)) void pinbench_gravity(const Vec &q, const Vec &, const Vec &, Scalars) {
  pin::computeGeneralizedGravity(B.model, *B.data, q);
}
__attribute__((noinline)) void pinbench_coriolis(const Vec &q, const Vec &v, const Vec &, Scalars) {
  pin::computeCoriolisMatrix(B.model, *B.data, q, v);
}
__attribute__((noinline)) void pinbench_inverse_dynamics(const Vec &q, const Vec &v, const Vec &a, Scalars) {
  pin::rnea(B.model, *B.data, q, v, a);
}
__attribute__((noinline)) void pinbench_forward_dynamics(const Vec &q, const Vec &v, const Vec &tau, Scalars) {
  pin::aba(B.model, *B.data, q, v, tau);
}
__attribute__((noinline)) void pinbench_inverse_dynamics_derivatives(const Vec &q, const Vec &v, const Vec &a, Scalars) {
  pin::computeRNEADerivatives(B.model, *B.data, q, v, a);
}
__attribute__((noinline)) void pinbench_forward_dynamics_derivatives(const Vec &q, const Vec &v, const Vec &tau, Scalars) {
  pin::computeABADerivatives(B.model, *B.data, q, v, tau);
}
}

/* One RK4 stage at (xq, xv) with u held: ddq in data.ddq, its derivatives in W.Dq (incl. the
 * gravity-compensation term) and data.ddq_dv, M^-1 (symmetrised) in data.Minv. */
static void rk4_stage(const Vec &xq, const Vec &xv, const Vec &u, double gcomp) {
  pin::Data &d = *B.data;
  if (gcomp != 0.0) {
    pin::computeGeneralizedGravity(B.model, d, xq);
    W.uc = u + gcomp * d.g;
    W.dg.setZero();
    pin::computeGeneralizedGravityDerivatives(B.model, d, xq, W.dg);
  } else {
    W.uc = u;
  }
  pin::computeABADerivatives(B.model, d, xq, xv, W.uc);
  d.Minv.triangularView<Eigen::StrictlyLower>() = d.Minv.transpose();
  W.Dq = d.ddq_dq;
  if (gcomp != 0.0) W.Dq.noalias() += gcomp * d.Minv * W.dg;
}

/* out = c * A_i X + (A_i when add_A) with A_i = [0 I; Dq Dv], blockwise */
static void stage_product(const Eigen::MatrixXd &X, double c, Eigen::MatrixXd &out) {
  const Eigen::Index n = B.n;
  const pin::Data &d = *B.data;
  out.topRows(n) = c * X.bottomRows(n);
  out.bottomRows(n).noalias() = c * W.Dq * X.topRows(n);
  out.bottomRows(n).noalias() += c * d.ddq_dv * X.bottomRows(n);
}

extern "C" __attribute__((noinline)) void pinbench_plant_rk4_jacobian(const Vec &q, const Vec &v, const Vec &u, Scalars s) {
  const double dt = s[0], gcomp = s[1];
  const Eigen::Index n = B.n;
  const pin::Data &d = *B.data;
  static const double c[4] = {0.0, 0.5, 0.5, 1.0}, w[4] = {1.0, 2.0, 2.0, 1.0};
  for (int i = 0; i < 4; ++i) {
    if (i == 0) {
      rk4_stage(q, v, u, gcomp);
    } else {
      W.xq = q + c[i] * dt * W.fq;
      W.xv = v + c[i] * dt * W.fv;
      rk4_stage(W.xq, W.xv, u, gcomp);
    }
    W.fq = i == 0 ? v : W.xv;
    W.fv = d.ddq;
    if (i == 0) { /* K1 = A1, Ku1 = B1 */
      W.Kn.setZero();
      W.Kun.setZero();
    } else { /* K_i = A_i + c dt A_i K_(i-1), Ku_i = c dt A_i Ku_(i-1) + B_i */
      stage_product(W.K, c[i] * dt, W.Kn);
      stage_product(W.Ku, c[i] * dt, W.Kun);
    }
    W.Kn.topRightCorner(n, n).diagonal().array() += 1.0;
    W.Kn.bottomLeftCorner(n, n) += W.Dq;
    W.Kn.bottomRightCorner(n, n) += d.ddq_dv;
    W.Kun.bottomRows(n) += d.Minv;
    W.K.swap(W.Kn);
    W.Ku.swap(W.Kun);
    if (i == 0) {
      W.Asum = W.K;
      W.Bsum = W.Ku;
    } else {
      W.Asum += w[i] * W.K;
      W.Bsum += w[i] * W.Ku;
    }
  }
  W.A = (dt / 6.0) * W.Asum;
  W.A.diagonal().array() += 1.0;
  W.Bm = (dt / 6.0) * W.Bsum;
}

extern "C" __attribute__((noinline)) void pinbench_empty(const Vec &q, const Vec &, const Vec &, Scalars) {
  __asm__ __volatile__("" : : "r"(q.data()) : "memory");
}

typedef void (*call_fn)(const Vec &, const Vec &, const Vec &, Scalars);

/* The outputs of one function after a call: (quantity name, pointer, size, rows of a row-major
 * matrix or 0) — the accumulation cycles through all of them, the dump prints them column-major
 * (Pinocchio keeps dtau_dq, dtau_dv, ddq_dq, ddq_dv and Minv row-major). M is dumped symmetrised
 * from its upper triangle (what crba fills); the timed loop reads it as crba left it. */
struct Output {
  std::string name;
  const double *ptr;
  int size;
  int rowmajor_rows = 0;
};

/* a matrix output, its storage order from its type */
template <class M>
static Output mat(const char *name, const M &m) {
  return {name, m.data(), (int)m.size(), M::IsRowMajor ? (int)m.rows() : 0};
}

static std::vector<Output> outputs_of(const std::string &fn) {
  pin::Data &d = *B.data;
  const int n = B.n;
  if (fn == "fk") return {{"T", d.oMf[B.tool].rotation().data(), 9}, {"p", d.oMf[B.tool].translation().data(), 3}};
  if (fn == "fk_jac")
    return {{"T", d.oMf[B.tool].rotation().data(), 9}, {"p", d.oMf[B.tool].translation().data(), 3},
            {"J", J_tool.data(), 6 * n}};
  if (fn == "mass") return {{"M", d.M.data(), n * n}};
  if (fn == "gravity") return {{"g", d.g.data(), n}};
  if (fn == "coriolis") return {{"C", d.C.data(), n * n}};
  if (fn == "inverse_dynamics") return {{"tau", d.tau.data(), n}};
  if (fn == "forward_dynamics") return {{"qdd", d.ddq.data(), n}};
  if (fn == "inverse_dynamics_derivatives") return {mat("dtau_dq", d.dtau_dq), mat("dtau_dqd", d.dtau_dv)};
  if (fn == "forward_dynamics_derivatives")
    return {{"qdd", d.ddq.data(), n}, mat("dqdd_dq", d.ddq_dq), mat("dqdd_dqd", d.ddq_dv), mat("dqdd_du", d.Minv)};
  if (fn == "plant_rk4_jacobian") return {mat("A", W.A), mat("B", W.Bm)};
  if (fn == "empty") return {{"q", nullptr, 0}};
  throw std::runtime_error("unknown function " + fn);
}

struct Fn {
  std::string name;
  call_fn call;
  int nin = 3;                  /* how many of q, v, a (or tau) the function reads */
  int nscalars = 0;             /* scalar inputs after the vectors (plant_rk4_jacobian: dt, gcomp) */
  Vec base[3], scale[3], in[3]; /* q, v, a (or tau) */
  double sbase[2] = {0, 0}, sscale[2] = {0, 0}, sin_[2] = {0, 0};
  std::vector<Output> out;      /* pointers into B.data, stable after construction */
  std::vector<const double *> flat;

  void setup() {
    for (int k = 0; k < 3; ++k) in[k] = base[k];
    for (int k = 0; k < 2; ++k) sin_[k] = sbase[k];
  }
  double loop(long calls) {
    double acc = 0.0;
    size_t j = 0;
    for (long c = 0; c < calls; ++c) {
      const double t = bench_pert[c & 15];
      for (int k = 0; k < nin; ++k) { /* plain loops, as the C harness perturbs its inputs */
        double *dst = in[k].data();
        const double *b = base[k].data(), *s = scale[k].data();
        for (Eigen::Index i = 0; i < in[k].size(); ++i) dst[i] = b[i] + t * s[i];
      }
      for (int k = 0; k < nscalars; ++k) sin_[k] = sbase[k] + t * sscale[k];
      call(in[0], in[1], in[2], sin_);
      if (!flat.empty()) {
        acc += *flat[j];
        if (++j == flat.size()) j = 0;
      }
    }
    for (const double *p : flat) acc += *p;
    return acc;
  }
};

static const std::map<std::string, call_fn> CALLS = {
    {"fk", pinbench_fk},
    {"fk_jac", pinbench_fk_jac},
    {"mass", pinbench_mass},
    {"gravity", pinbench_gravity},
    {"coriolis", pinbench_coriolis},
    {"inverse_dynamics", pinbench_inverse_dynamics},
    {"forward_dynamics", pinbench_forward_dynamics},
    {"inverse_dynamics_derivatives", pinbench_inverse_dynamics_derivatives},
    {"forward_dynamics_derivatives", pinbench_forward_dynamics_derivatives},
    {"plant_rk4_jacobian", pinbench_plant_rk4_jacobian},
    {"empty", pinbench_empty},
};

/* Inputs file: "fn <name> <nin> [<nscalars>]" followed by "base v..." and "scale v..." with 3n
 * values each (q, then v, then a or tau; zeros where the function takes fewer), then the nscalars
 * scalar inputs (plant_rk4_jacobian: dt, gcomp). */
static std::vector<Fn> load_inputs(const char *path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(std::string("cannot read inputs file ") + path);
  std::vector<Fn> fns;
  std::string line, key;
  const int n = B.n;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    if (!(ls >> key)) continue;
    if (key == "fn") {
      Fn f;
      ls >> f.name >> f.nin;
      if (ls.fail() || f.nin < 1 || f.nin > 3) throw std::runtime_error("bad fn line: " + line);
      if (!(ls >> f.nscalars)) f.nscalars = 0;
      if (f.nscalars < 0 || f.nscalars > 2) throw std::runtime_error("bad fn line: " + line);
      auto it = CALLS.find(f.name);
      if (it == CALLS.end()) throw std::runtime_error("unknown function " + f.name);
      f.call = it->second;
      fns.push_back(f);
    } else if (key == "base" || key == "scale") {
      if (fns.empty()) throw std::runtime_error("inputs before fn");
      Vec *dst = key == "base" ? fns.back().base : fns.back().scale;
      for (int k = 0; k < 3; ++k) {
        dst[k].resize(n);
        for (int i = 0; i < n; ++i) ls >> dst[k][i];
      }
      double *sdst = key == "base" ? fns.back().sbase : fns.back().sscale;
      for (int k = 0; k < fns.back().nscalars; ++k) ls >> sdst[k];
      if (ls.fail()) throw std::runtime_error("bad inputs line: " + line);
    }
  }
  J_tool = pin::Data::Matrix6x::Zero(6, n);
  for (Eigen::MatrixXd *m : {&W.K, &W.Kn, &W.Asum, &W.A}) *m = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  for (Eigen::MatrixXd *m : {&W.Ku, &W.Kun, &W.Bsum, &W.Bm}) *m = Eigen::MatrixXd::Zero(2 * n, n);
  W.Dq = Eigen::MatrixXd::Zero(n, n);
  W.dg = Eigen::MatrixXd::Zero(n, n);
  for (Vec *v : {&W.xq, &W.xv, &W.fq, &W.fv, &W.uc}) *v = Vec::Zero(n);
  for (Fn &f : fns) {
    for (int k = 0; k < 3; ++k) {
      if (f.base[k].size() != n) f.base[k] = Vec::Zero(n);
      if (f.scale[k].size() != n) f.scale[k] = Vec::Zero(n);
    }
    f.setup();
    f.out = outputs_of(f.name);
    for (const Output &o : f.out)
      for (int i = 0; i < o.size; ++i) f.flat.push_back(o.ptr + i);
  }
  return fns;
}

/* ---- timing (as bench/harness_template.c) --------------------------------------------------- */

static double now_ns() {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static double timed_loop(Fn &f, long calls) {
  const double t0 = now_ns();
  const double acc = f.loop(calls);
  const double t1 = now_ns();
  bench_sink += acc;
  return t1 - t0;
}

static void time_all(std::vector<Fn *> &fns, int repeats, double target_ns, double warmup_ns) {
  std::vector<long> big(fns.size());
  std::vector<double> ns(fns.size() * (size_t)(repeats > 0 ? repeats : 1));
  for (size_t f = 0; f < fns.size(); ++f) {
    Fn &b = *fns[f];
    long calls = 1;
    double el, spent = 0.0;
    b.setup();
    while ((el = timed_loop(b, calls)) < 0.1 * target_ns && calls < (1L << 40)) calls *= 2;
    while (spent < warmup_ns) spent += timed_loop(b, calls);
    el = timed_loop(b, calls);
    big[f] = (long)(target_ns * (double)calls / (el > 1.0 ? el : 1.0));
    if (big[f] < 1) big[f] = 1;
    fprintf(stderr, "bench: calibrated pinocchio %s: %ld calls a repeat\n", b.name.c_str(), big[f]);
  }
  for (int r = 0; r < repeats; ++r) {
    for (size_t f = 0; f < fns.size(); ++f)
      ns[f * (size_t)repeats + (size_t)r] = timed_loop(*fns[f], big[f]) / (double)big[f];
    if ((r + 1) % 5 == 0 || r + 1 == repeats) fprintf(stderr, "bench: round %d/%d done\n", r + 1, repeats);
  }
  for (size_t f = 0; f < fns.size(); ++f) {
    printf("time %s %ld", fns[f]->name.c_str(), big[f]);
    for (int r = 0; r < repeats; ++r) printf(" %.4f", ns[f * (size_t)repeats + (size_t)r]);
    printf("\n");
  }
  fflush(stdout);
}

static void pin_cpu(int cpu) {
#ifdef __linux__
  cpu_set_t set;
  if (cpu < 0) return;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0) perror("sched_setaffinity");
#else
  (void)cpu;
#endif
}

static bool selected(const std::string &name, int argc, char **argv, int first) {
  if (first >= argc) return true;
  for (int a = first; a < argc; ++a)
    if (name == argv[a]) return true;
  return false;
}

int main(int argc, char **argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s MODEL INPUTS list | dump | time R TARGET_MS WARMUP_MS [CPU] [fn...] | count K [fn...]\n",
            argv[0]);
    return 2;
  }
  try {
    load_model(argv[1]);
    std::vector<Fn> fns = load_inputs(argv[2]);
    const std::string mode = argv[3];
    if (mode == "list") {
      printf("callgrind_h %d\npinocchio %s\nnq %d nv %d njoints %d\n", BENCH_HAVE_CALLGRIND_H, PINOCCHIO_VERSION,
             (int)B.model.nq, (int)B.model.nv, (int)B.model.njoints);
      for (Fn &f : fns) printf("fn %s\n", f.name.c_str());
      return 0;
    }
    if (mode == "dump") {
      for (Fn &f : fns) {
        f.setup();
        f.call(f.in[0], f.in[1], f.in[2], f.sin_);
        if (f.name == "mass") B.data->M.triangularView<Eigen::StrictlyLower>() = B.data->M.transpose();
        if (f.name == "forward_dynamics_derivatives")
          B.data->Minv.triangularView<Eigen::StrictlyLower>() = B.data->Minv.transpose();
        for (const Output &o : f.out) {
          printf("out %s %s", f.name.c_str(), o.name.c_str());
          const int r = o.rowmajor_rows, c = r > 0 ? o.size / r : 0;
          for (int i = 0; i < o.size; ++i) printf(" %.17g", r > 0 ? o.ptr[(i % r) * c + i / r] : o.ptr[i]);
          printf("\n");
        }
      }
      return 0;
    }
    if (mode == "time" && argc >= 7) {
      const int repeats = atoi(argv[4]);
      const double target_ns = atof(argv[5]) * 1e6, warmup_ns = atof(argv[6]) * 1e6;
      int first = 7;
      if (argc >= 8) {
        pin_cpu(atoi(argv[7]));
        first = 8;
      }
      std::vector<Fn *> sel;
      for (Fn &f : fns)
        if (selected(f.name, argc, argv, first)) sel.push_back(&f);
      time_all(sel, repeats, target_ns, warmup_ns);
      return 0;
    }
    if (mode == "count" && argc >= 5) {
      const long k = atol(argv[4]);
      for (Fn &f : fns) {
        if (!selected(f.name, argc, argv, 5)) continue;
        f.setup();
        bench_sink += f.loop(16); /* warm: first calls are not counted */
        CALLGRIND_ZERO_STATS;
        bench_sink += f.loop(k);
        CALLGRIND_DUMP_STATS_AT(f.name.c_str());
      }
      return 0;
    }
  } catch (const std::exception &e) {
    fprintf(stderr, "pinocchio_harness: %s\n", e.what());
    return 1;
  }
  fprintf(stderr, "%s: bad arguments\n", argv[0]);
  return 2;
}
