#!/usr/bin/env bash
# Side-by-side: codim's solvers and Eigen 3.4's on the same .mtx files, same machine, 2 threads.
# Needs: apt-get install libeigen3-dev. Usage: benches/peers/run_eigen.sh [tol]
set -euo pipefail
cd "$(dirname "$0")/../.."
tol=${1:-1e-9}
out=${OUT:-/tmp/codim-peers}
mkdir -p "$out"
g++ -O3 -march=native -fopenmp -DNDEBUG -I/usr/include/eigen3 benches/peers/eigen_solve.cpp -o "$out/eigen_solve"
cargo build --release -q
for m in poisson:64 poisson:96 convdiff:64; do
  kind=${m%%:*}; n=${m##*:}
  f="$out/$kind$n.mtx"
  [ -f "$f" ] || ./target/release/codim gallery "$kind" --n "$n" --out "$f"
  echo "== $kind $n³ tol $tol"
  if [ "$kind" = poisson ]; then
    OMP_NUM_THREADS=2 "$out/eigen_solve" "$f" "$tol" all
  else
    # CG does not apply to a non-symmetric matrix.
    OMP_NUM_THREADS=2 "$out/eigen_solve" "$f" "$tol" bicgstab-diag
    OMP_NUM_THREADS=2 "$out/eigen_solve" "$f" "$tol" bicgstab-ilut
  fi
  for s in bicgstab-ilu0 bicgstab-jacobi gmres-ilu0 cg-mic0 cg-ic0 cg-jacobi; do
    case "$kind:$s" in convdiff:cg-*) continue;; esac
    ./target/release/codim --threads 2 solve --matrix "$f" --solver "$s" --tol "$tol" --json | tr -d '\n' | sed 's/"history": \[[^]]*\],//; s/  */ /g'; echo
  done
done
