"""The paper's numbers (Table 1) and closed forms, written out independently
of the Rust code so that tests compare the FMUs against the physics, not
against themselves."""

import math

M, R, L, H, B = 3700.0, 0.5, 5.0, 0.3, 1.1
K, C, PHI, MU_L, MU_T, G = 0.02, 70000.0, 0.67, 0.6, 0.8, 9.81
I = M * (L**2 + B**2) / 12.0
W = M * G
F_MAX = H * L * C + W / 2.0 * math.tan(PHI)  # eq. (22)


def traction(i: float) -> float:
    """Eq. (23) as printed, for 0 < i <= 1."""
    return F_MAX * (1.0 - K / (i * L) * (1.0 - math.exp(-i * L / K)))


def bisect(f, lo: float, hi: float, n: int = 200) -> float:
    flo = f(lo)
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def straight_run_slip() -> float:
    """Slip at which one track's traction equals its resistance mu_l W/2."""
    return bisect(lambda i: traction(i) - MU_L * W / 2.0, 1e-12, 1.0)


def wong_spin_moment() -> float:
    """Moment needed to spin in place: Wong's mu_t W l/4 plus the two
    longitudinal resistances, which oppose tracks running in opposite
    directions, mu_l W b/2."""
    return MU_T * W * L / 4.0 + MU_L * W * B / 2.0
