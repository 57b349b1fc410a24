/* Peer (a) of `python -m bench --peers`: Pinocchio templated on casadi::SX (the pin wheel's
 * pinocchio/autodiff/casadi.hpp). Every function of bench/peers_algos.hpp is evaluated on SX
 * inputs and wrapped in a casadi::Function, saved with Function::save; bench/peers.py loads it
 * with casadi.Function.load and has CasADi generate its C. bench/peers.py compiles this program
 * once and caches it (bench/cxx.py).
 *
 *   pin_sx MODEL_FILE OUT_DIR PREFIX [function ...]
 *
 * writes OUT_DIR/<function>.casadi, named PREFIX_<function>, for each function (all of them when
 * none is named) and prints "fn <function> <n_nodes> <seconds>". */
#include "pinocchio/autodiff/casadi.hpp"

#include <casadi/casadi.hpp>

#include <chrono>
#include <cstdio>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba-derivatives.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea-derivatives.hpp"
#include "pinocchio/algorithm/rnea.hpp"

#include "peers_algos.hpp"
#include "peers_model.hpp"

namespace pin = pinocchio;
using casadi::SX;

static SX dense_sx(const peers::MatX<SX> &E) {
  SX out = SX::zeros(E.rows(), E.cols());
  for (Eigen::Index i = 0; i < E.rows(); ++i)
    for (Eigen::Index j = 0; j < E.cols(); ++j) out(i, j) = E(i, j);
  return out;
}

static peers::VecX<SX> eigen_of(const SX &x) {
  peers::VecX<SX> e(x.size1());
  for (casadi_int i = 0; i < x.size1(); ++i) e[i] = x(i);
  return e;
}

int main(int argc, char **argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s MODEL_FILE OUT_DIR PREFIX [function ...]\n", argv[0]);
    return 2;
  }
  try {
    const peers::ModelFile mf = peers::read_model(argv[1]);
    const std::string out_dir = argv[2], prefix = argv[3];
    const pin::ModelTpl<SX> model = mf.model.cast<SX>();
    const casadi_int n = model.nv;
    for (const peers::FnSpec &spec : peers::fn_specs()) {
      bool wanted = argc == 4;
      for (int k = 4; k < argc; ++k) wanted = wanted || spec.name == argv[k];
      if (!wanted) continue;
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<SX> args;
      for (const std::string &in : spec.ins) args.push_back(SX::sym(in, n));
      while (args.size() < 3) args.push_back(SX::zeros(n, 1));
      pin::DataTpl<SX> data(model); /* fresh data: nothing left from the previous function */
      const auto outs = peers::evaluate<SX>(spec.name, model, data, mf.tip, eigen_of(args[0]), eigen_of(args[1]),
                                            eigen_of(args[2]));
      std::vector<SX> res;
      for (const auto &o : outs) res.push_back(dense_sx(o));
      args.resize(spec.ins.size());
      casadi::Function f(prefix + "_" + spec.name, args, res, spec.ins, spec.outs);
      f.save(out_dir + "/" + spec.name + ".casadi");
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      printf("fn %s %lld %.3f\n", spec.name.c_str(), (long long)f.n_nodes(), s);
      fflush(stdout);
    }
  } catch (const std::exception &e) {
    fprintf(stderr, "pin_sx: %s\n", e.what());
    return 1;
  }
  return 0;
}
