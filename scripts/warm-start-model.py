#!/usr/bin/env python3
"""One smooth mode of the pressure solve, stepped as the solver steps it (needs numpy).

Why a warm-started solve of a few Jacobi iterations lets a deep pool run away
(docs/known-problems.md, the deep-pool entry). A mode of the PPE with eigenvalue
lambda is reduced per iteration by the factor (1 - g), g = omega lambda / a_ii, so
K iterations from the warm start remove the share f = 1 - (1 - g)^K of its error.
In units where Delta t drops out (P = Delta t K^2 p / rho0, U the mode's velocity
divergence, E its density error over Delta t), one step is

    P' = (1 - f) P + f (k_c E + U)     the solve, from last step's P
    U' = U - P'                        the pressure acceleration
    E' = E + U'                        the integration

The warm start carries P from step to step, so the density term k_c E is summed
step after step: an integral controller on the density error. The script prints,
for each variant, the largest growth factor per step over all g in (1e-5, 1].
Delta t does not appear, so a step's growth is the same at any Delta t, and a
shorter step grows faster per second.
"""
import numpy as np

G = np.logspace(-5, 0, 400)


def growth(step, states, k, kc):
    worst, at = 0.0, 0.0
    for g in G:
        f = 1.0 - (1.0 - g) ** k
        m = np.column_stack([step(np.eye(states)[j], f, k * g, kc) for j in range(states)])
        r = max(abs(np.linalg.eigvals(m)))
        if r > worst:
            worst, at = r, g
    return worst, at


def today(x, f, lin, kc):
    p, u, e = x
    p2 = (1 - f) * p + f * (kc * e + u)
    u2 = u - p2
    return np.array([p2, u2, e + u2])


def velocity_only(x, f, lin, kc):
    return today(x, f, lin, 0.0)


def density_part_cold(x, f, lin, kc):
    """The next warm start leaves out the linear estimate K g k_c E of the density
    term's share (exact for smooth modes): the throwaway build measured in the doc."""
    p2, u2, e2 = today(x, f, lin, kc)
    return np.array([p2 - lin * kc * x[2], u2, e2])


if __name__ == "__main__":
    for name, step in [("today", today), ("velocity term only", velocity_only),
                       ("density part cold", density_part_cold)]:
        for k in (2, 10):
            for kc in (1.0, 0.5, 0.2):
                r, g = growth(step, 3, k, kc)
                print(f"{name:20s} K = {k:2d}  k_c = {kc:3.1f}: largest growth {r:.4f} per step (at g = {g:.2e})")
