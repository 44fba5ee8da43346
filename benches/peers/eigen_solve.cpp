// Peer comparison: solve a MatrixMarket system with Eigen 3.4's iterative solvers and print
// iterations, residual and seconds, in the same format as `codim solve --json` fields.
// Build and run with ./run_eigen.sh (needs Debian's libeigen3-dev; not part of CI).
#include <Eigen/Sparse>
#include <unsupported/Eigen/SparseExtra>
#include <chrono>
#include <cstdio>
#include <string>

using SpMat = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Vec = Eigen::VectorXd;

template <class Solver>
void run(const char* name, Solver& s, const SpMat& a, const Vec& b, double tol) {
  s.setTolerance(tol);
  s.setMaxIterations(100000);
  auto t0 = std::chrono::steady_clock::now();
  s.compute(a);
  auto t1 = std::chrono::steady_clock::now();
  Vec x = s.solve(b);
  auto t2 = std::chrono::steady_clock::now();
  double res = (b - a * x).norm() / b.norm();
  std::printf("{\"solver\": \"%s\", \"iterations\": %ld, \"residual\": %.3e, \"setup_seconds\": %.4f, \"solve_seconds\": %.4f}\n",
              name, (long)s.iterations(), res, std::chrono::duration<double>(t1 - t0).count(),
              std::chrono::duration<double>(t2 - t1).count());
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: eigen_solve A.mtx tol [which: all|bicgstab-diag|cg-diag|cg-ic|bicgstab-ilut]\n");
    return 2;
  }
  SpMat a;
  if (!Eigen::loadMarket(a, argv[1])) {
    std::fprintf(stderr, "cannot read %s\n", argv[1]);
    return 1;
  }
  double tol = std::stod(argv[2]);
  std::string which = argc > 3 ? argv[3] : "all";
  Vec b = Vec::Ones(a.rows());
  if (which == "all" || which == "bicgstab-diag") {
    Eigen::BiCGSTAB<SpMat, Eigen::DiagonalPreconditioner<double>> s;
    run("eigen-bicgstab-diag", s, a, b, tol);
  }
  if (which == "all" || which == "cg-diag") {
    Eigen::ConjugateGradient<SpMat, Eigen::Lower | Eigen::Upper, Eigen::DiagonalPreconditioner<double>> s;
    run("eigen-cg-diag", s, a, b, tol);
  }
  if (which == "all" || which == "cg-ic") {
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper, Eigen::IncompleteCholesky<double>> s;
    Eigen::SparseMatrix<double> ac = a;
    run("eigen-cg-ichol", s, ac, b, tol);
  }
  if (which == "bicgstab-ilut") {
    Eigen::BiCGSTAB<SpMat, Eigen::IncompleteLUT<double>> s;
    s.preconditioner().setDroptol(1e-2);
    s.preconditioner().setFillfactor(5);
    run("eigen-bicgstab-ilut", s, a, b, tol);
  }
  return 0;
}
