#!/usr/bin/env python3
"""Predicted strong scaling of a 512³ water bell over MPI ranks (docs/performance/distributed.md).

A model, not a measurement: the compute rates and bytes per particle are measured on this
machine (docs/performance/scaling.md); the network numbers are assumptions named below.
Run: python3 docs/performance/distributed_model.py
"""
import math

# Measured here (2 cores; docs/performance/scaling.md), per particle and step, in core-seconds.
VOLUME_RATE = 2 * 8.284 / 4_124_160  # dam break 128³: transfers, projection, advection
# The coupled solve and the codim-1 side of the 64³ droplet collision, per skin particle.
SHEET_RATE = 2 * (1.818 + 0.920) / 26_512
STATE_BYTES = 180  # x, u, normal (3×24), m, r, area, thickness (4×8), codim, fixed, APIC C (72)

# The paper's water bell at 192³ (273k volume + 163k sheet and rim particles), scaled to 512³
# at the same sampling: volume particles with the cube of the resolution, sheet particles
# with its square.
SCALE = 512 / 192
N_VOLUME = 273_000 * SCALE**3
N_SHEET = 163_000 * SCALE**2
PER_CELL_VOLUME = 8  # sampling 2: particles per liquid cell
PER_CELL_SHEET = 4  # particles per cell² of sheet
HALO = 2  # cells: trilinear/APIC stencils and the MLS support of one cell each side

# Assumed network (a 100 Gb/s InfiniBand cluster) and solver behaviour.
LATENCY = 2e-6  # s per message
BANDWIDTH = 10e9  # bytes/s per rank
COUPLED_ITERATIONS = 300  # BiCGSTAB a step (27–636 measured at 64³)
PROJECTION_ITERATIONS = 18  # cg-mg a step (13–18 measured, 64³–256³)
MG_LEVELS = 7
MG_HALOS_PER_LEVEL = 4 * 2 + 4  # 4ν + 4 with ν = 2: sweeps, residual, transfers
IMBALANCE = 0.10  # recursive bisection by particle cost, rebalanced every few steps


def step_time(p: int) -> dict:
    work = N_VOLUME * VOLUME_RATE + N_SHEET * SHEET_RATE  # core-seconds a step
    compute = work / p * (1 + (IMBALANCE if p > 1 else 0))
    if p == 1:
        return {"p": p, "compute": compute, "halo": 0.0, "latency": 0.0, "total": compute}
    # A rank's volume as a cube of liquid cells, its sheet as a square patch.
    side = (N_VOLUME / p / PER_CELL_VOLUME) ** (1 / 3)
    patch = math.sqrt(N_SHEET / p / PER_CELL_SHEET)
    halo_particles = 6 * side**2 * HALO * PER_CELL_VOLUME + 4 * patch * HALO * PER_CELL_SHEET
    # Particles' state once a step (ghosts and migration), the grid's faces summed after
    # P2G (momentum and mass per component), the pressure halo per projection iteration and
    # per multigrid level, the surface unknowns' halo per coupled iteration (2 products).
    bytes_step = (
        2 * halo_particles * STATE_BYTES
        + 6 * side**2 * HALO * 6 * 8
        + PROJECTION_ITERATIONS * 6 * side**2 * 8 * (1 + MG_HALOS_PER_LEVEL * 4 / 3)
        + COUPLED_ITERATIONS * 2 * 4 * patch * HALO * PER_CELL_SHEET * 3 * 8
    )
    halo = bytes_step / BANDWIDTH
    neighbours = 26  # boxes touch up to 26 others
    messages = (
        3 * neighbours
        + PROJECTION_ITERATIONS * neighbours * (1 + MG_LEVELS * MG_HALOS_PER_LEVEL)
        + COUPLED_ITERATIONS * 2 * neighbours
    )
    reductions = PROJECTION_ITERATIONS * 2 + COUPLED_ITERATIONS * 4
    latency = messages * LATENCY + reductions * LATENCY * math.log2(p)
    total = compute + halo + latency
    return {"p": p, "compute": compute, "halo": halo, "latency": latency, "total": total}


def main() -> None:
    print(f"512³ water bell: {N_VOLUME / 1e6:.2f}M volume + {N_SHEET / 1e6:.2f}M sheet particles")
    base = step_time(1)["total"]
    print("| ranks | compute s | halo bytes s | latency s | s/step | speed-up | efficiency |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for p in [1, 2, 8, 32, 128, 512, 2048, 8192]:
        t = step_time(p)
        s = base / t["total"]
        print(
            f"| {p} | {t['compute']:.3g} | {t['halo']:.2g} | {t['latency']:.2g} | "
            f"{t['total']:.3g} | {s:.0f} | {s / p:.0%} |"
        )


if __name__ == "__main__":
    main()
