/* The quantities the Pinocchio peers compute, written once for any Pinocchio scalar (casadi::SX in
 * bench/pin_sx.cpp, CppAD::AD<CppAD::cg::CG<double>> in bench/pin_cg.cpp), named after our
 * functions (the suffixes of cobot_casadi/symbolic/registry.py) with our inputs and outputs:
 *
 *   fk_jac                        q          -> T (4x4), J (6xn: [v; w] of the tool origin, world axes)
 *                                               computeFrameJacobian(..., LOCAL_WORLD_ALIGNED), oMf[tip]
 *   mass                          q          -> M   crba, symmetrised (Pinocchio fills the upper triangle)
 *   gravity                       q          -> g   computeGeneralizedGravity
 *   coriolis                      q, qd      -> C   computeCoriolisMatrix
 *   inverse_dynamics              q, qd, qdd -> tau rnea
 *   forward_dynamics              q, qd, u   -> qdd aba
 *   inverse_dynamics_derivatives  q, qd, qdd -> dtau_dq, dtau_dqd            computeRNEADerivatives
 *   forward_dynamics_derivatives  q, qd, u   -> qdd, dqdd_dq, dqdd_dqd, dqdd_du (M^-1, symmetrised)
 *                                                                             computeABADerivatives
 * Include after the scalar's header (pinocchio/autodiff/casadi.hpp or pinocchio/codegen/cppadcg.hpp)
 * and the algorithm headers. */
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace peers {

template <typename S>
using MatX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <typename S>
using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;

struct FnSpec {
  std::string name;
  std::vector<std::string> ins;
  std::vector<std::string> outs;
};

inline const std::vector<FnSpec> &fn_specs() {
  static const std::vector<FnSpec> specs = {
      {"fk_jac", {"q"}, {"T", "J"}},
      {"mass", {"q"}, {"M"}},
      {"gravity", {"q"}, {"g"}},
      {"coriolis", {"q", "qd"}, {"C"}},
      {"inverse_dynamics", {"q", "qd", "qdd"}, {"tau"}},
      {"forward_dynamics", {"q", "qd", "u"}, {"qdd"}},
      {"inverse_dynamics_derivatives", {"q", "qd", "qdd"}, {"dtau_dq", "dtau_dqd"}},
      {"forward_dynamics_derivatives", {"q", "qd", "u"}, {"qdd", "dqdd_dq", "dqdd_dqd", "dqdd_du"}},
  };
  return specs;
}

template <typename S>
void symmetrise_upper(MatX<S> &M) {
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = j + 1; i < M.rows(); ++i) M(i, j) = M(j, i);
}

/* Function `name` at (q, v, w), w = qdd or u: its outputs as dense matrices. */
template <typename S>
std::vector<MatX<S>> evaluate(const std::string &name, const pinocchio::ModelTpl<S> &model,
                              pinocchio::DataTpl<S> &data, pinocchio::FrameIndex tip, const VecX<S> &q,
                              const VecX<S> &v, const VecX<S> &w) {
  namespace pin = pinocchio;
  const Eigen::Index n = model.nv;
  if (name == "fk_jac") {
    MatX<S> J = MatX<S>::Zero(6, n);
    pin::computeFrameJacobian(model, data, q, tip, pin::LOCAL_WORLD_ALIGNED, J);
    MatX<S> T = data.oMf[tip].toHomogeneousMatrix();
    return {T, J};
  }
  if (name == "mass") {
    pin::crba(model, data, q);
    MatX<S> M = data.M;
    symmetrise_upper(M);
    return {M};
  }
  if (name == "gravity") return {MatX<S>(pin::computeGeneralizedGravity(model, data, q))};
  if (name == "coriolis") return {MatX<S>(pin::computeCoriolisMatrix(model, data, q, v))};
  if (name == "inverse_dynamics") return {MatX<S>(pin::rnea(model, data, q, v, w))};
  if (name == "forward_dynamics") return {MatX<S>(pin::aba(model, data, q, v, w))};
  if (name == "inverse_dynamics_derivatives") {
    MatX<S> dq = MatX<S>::Zero(n, n), dv = MatX<S>::Zero(n, n), da = MatX<S>::Zero(n, n);
    pin::computeRNEADerivatives(model, data, q, v, w, dq, dv, da);
    return {dq, dv};
  }
  if (name == "forward_dynamics_derivatives") {
    MatX<S> dq = MatX<S>::Zero(n, n), dv = MatX<S>::Zero(n, n), dtau = MatX<S>::Zero(n, n);
    pin::computeABADerivatives(model, data, q, v, w, dq, dv, dtau);
    symmetrise_upper(dtau);
    return {MatX<S>(data.ddq), dq, dv, dtau};
  }
  throw std::runtime_error("unknown function " + name);
}

}  // namespace peers
