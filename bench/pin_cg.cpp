/* Peer (c) of `python -m bench --peers`: Pinocchio's CppADCodeGen code generator (the pin wheel's
 * pinocchio/codegen/cppadcg-algo.hpp, CppAD and CppADCodeGen from PyPI cmeel-cppad and
 * cmeel-cppadcodegen). bench/peers.py compiles this program once and caches it (bench/cxx.py).
 *
 *   pin_cg MODEL_FILE OUT_DIR PREFIX [function ...]   the functions of bench/peers_algos.hpp, each
 *       through pinocchio::CodeGenBase (the model cast to AD<CG<double>>, CppAD::Independent, the
 *       algorithm, ADFun::Dependent, optimize("no_compare_op"), zero-order forward source only);
 *       input x = [q; qd; qdd|u] (as many as the function reads), output y = its outputs one after
 *       the other, each column-major
 *   pin_cg MODEL_FILE OUT_DIR PREFIX --native          Pinocchio's own CodeGen classes as shipped:
 *       CodeGenCRBA (M's upper triangle row by row, Convention::WORLD), CodeGenRNEA, CodeGenABA
 *       (Convention::WORLD), CodeGenRNEADerivatives and CodeGenABADerivatives (three row-major n x n
 *       blocks: d/dq, d/dv, d/da resp. d/dtau), x = [q; v; a|tau]
 *
 * The C sources are saved with CppAD::cg::SaveFilesModelLibraryProcessor (ModelLibraryCSourceGen::
 * saveSources does not compile in CppADCodeGen 2.4.3: it calls ModelCSourceGen::getSources()
 * without its two arguments) instead of Pinocchio's compileLib (which builds a shared library with
 * -Ofast): bench/peers.py compiles <name>_forward_zero.c with the bench's own flags. For each
 * function it writes OUT_DIR/<name>/ and prints "fn <name> <n_inputs> <n_outputs> <seconds>". */
#include "pinocchio/codegen/cppadcg.hpp"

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
#include "pinocchio/codegen/cppadcg-algo.hpp"

#include "peers_algos.hpp"
#include "peers_model.hpp"

namespace pin = pinocchio;

static Eigen::Index n_outputs(const std::string &fn, Eigen::Index n) {
  if (fn == "fk_jac") return 16 + 6 * n;
  if (fn == "mass" || fn == "coriolis") return n * n;
  if (fn == "gravity" || fn == "inverse_dynamics" || fn == "forward_dynamics") return n;
  if (fn == "inverse_dynamics_derivatives") return 2 * n * n;
  return n + 3 * n * n; /* forward_dynamics_derivatives */
}

static void save_sources(CppAD::cg::ModelLibraryCSourceGen<double> &lib, const std::string &dir) {
  CppAD::cg::SaveFilesModelLibraryProcessor<double>::saveLibrarySourcesTo(lib, dir);
}

/* One of our functions through Pinocchio's CodeGenBase. */
struct OurFunction : public pin::CodeGenBase<double> {
  typedef pin::CodeGenBase<double> Base;
  std::string fn;
  int nin;
  pin::FrameIndex tip;

  OurFunction(const peers::ModelFile &mf, const peers::FnSpec &spec, const std::string &name)
      : Base(mf.model, (Eigen::DenseIndex)spec.ins.size() * mf.model.nv, n_outputs(spec.name, mf.model.nv), name, name),
        fn(spec.name), nin((int)spec.ins.size()), tip(mf.tip) {
    build_jacobian = false; /* zero-order forward only: the function itself */
  }

  void buildMap() override {
    CppAD::Independent(ad_X);
    const Eigen::Index n = ad_model.nv;
    peers::VecX<ADScalar> q = ad_X.segment(0, ad_model.nq), v = peers::VecX<ADScalar>::Zero(n),
                          w = peers::VecX<ADScalar>::Zero(n);
    if (nin >= 2) v = ad_X.segment(ad_model.nq, n);
    if (nin >= 3) w = ad_X.segment(ad_model.nq + n, n);
    const auto outs = peers::evaluate<ADScalar>(fn, ad_model, ad_data, tip, q, v, w);
    Eigen::Index k = 0;
    for (const auto &o : outs)
      for (Eigen::Index j = 0; j < o.cols(); ++j)
        for (Eigen::Index i = 0; i < o.rows(); ++i) ad_Y[k++] = o(i, j);
    if (k != ad_Y.size()) throw std::runtime_error("output size mismatch for " + fn);
    ad_fun.Dependent(ad_X, ad_Y);
    ad_fun.optimize("no_compare_op");
  }

  void save(const std::string &dir) {
    initLib();
    save_sources(*libcgen_ptr, dir);
  }
};

/* Pinocchio's own CodeGen classes: their source generators are protected members. */
template <class Gen>
struct Saved : public Gen {
  using Gen::Gen;
  void save(const std::string &dir) {
    this->build_jacobian = false;
    this->initLib();
    save_sources(*this->libcgen_ptr, dir);
  }
};

static double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template <class Gen>
static void native(const pin::Model &m, const std::string &out_dir, const std::string &name, int nx, int ny) {
  const auto t0 = std::chrono::steady_clock::now();
  Saved<Gen> g(m, name, name);
  g.save(out_dir + "/" + name);
  printf("fn %s %d %d %.3f\n", name.c_str(), nx, ny, seconds_since(t0));
  fflush(stdout);
}

int main(int argc, char **argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s MODEL_FILE OUT_DIR PREFIX [function ...|--native]\n", argv[0]);
    return 2;
  }
  try {
    const peers::ModelFile mf = peers::read_model(argv[1]);
    const std::string out_dir = argv[2], prefix = argv[3];
    if (argc == 5 && std::string(argv[4]) == "--native") {
      const pin::Model &m = mf.model;
      const int nq = (int)m.nq, nv = (int)m.nv, nx = nq + 2 * nv;
      native<pin::CodeGenCRBA<double>>(m, out_dir, prefix + "_crba", nq, nv * (nv + 1) / 2);
      native<pin::CodeGenRNEA<double>>(m, out_dir, prefix + "_rnea", nx, nv);
      native<pin::CodeGenABA<double>>(m, out_dir, prefix + "_aba", nx, nv);
      native<pin::CodeGenRNEADerivatives<double>>(m, out_dir, prefix + "_partial_rnea", nx, 3 * nv * nv);
      native<pin::CodeGenABADerivatives<double>>(m, out_dir, prefix + "_partial_aba", nx, 3 * nv * nv);
      return 0;
    }
    for (const peers::FnSpec &spec : peers::fn_specs()) {
      bool wanted = argc == 4;
      for (int k = 4; k < argc; ++k) wanted = wanted || spec.name == argv[k];
      if (!wanted) continue;
      const auto t0 = std::chrono::steady_clock::now();
      const std::string name = prefix + "_" + spec.name;
      OurFunction gen(mf, spec, name);
      gen.save(out_dir + "/" + name);
      printf("fn %s %d %d %.3f\n", name.c_str(), (int)gen.getInputDimension(), (int)gen.getOutputDimension(),
             seconds_since(t0));
      fflush(stdout);
    }
  } catch (const std::exception &e) {
    fprintf(stderr, "pin_cg: %s\n", e.what());
    return 1;
  }
  return 0;
}
