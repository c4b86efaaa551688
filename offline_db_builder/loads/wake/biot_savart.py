"""Induced velocity of straight vortex segments with a viscous core (numba-parallel Biot–Savart law).

Each vortex filament of the wake is discretised into straight segments between Lagrangian markers. The
velocity a
segment A→B of circulation Γ induces at a point P is the Biot–Savart law for a straight segment (Katz &
Plotkin,
*Low-Speed Aerodynamics*, 2nd ed., eq. 10.115) desingularised with the Vatistas n = 2 core (Vatistas, Kozel
& Mih
1991; the "n = 2" profile recommended for rotor tip vortices by Bhagwat & Leishman 2002):

    v = Γ/(4π) · (r1 × r2) · [r0 · (r1/|r1| − r2/|r2|)] / (|r0|² · sqrt(rc⁴ + h⁴))

with r0 = B − A, r1 = P − A, r2 = P − B and h = |r1 × r2| / |r0| the distance of P from the segment line.
Far from
the core (h ≫ rc) this is the classic inviscid law; inside it the swirl grows linearly, v_θ = Γ h/(2π rc²)
on an
infinite line, and peaks at h = rc.

The core radius grows with wake age ζ by the Squire/Bhagwat–Leishman diffusion law (Bhagwat & Leishman,
"Generalized
viscous vortex model for application to free-vortex wake and aeroacoustic calculations", AHS Forum 58, 2002;
Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed., eq. 10.94):

    rc(ζ) = sqrt(rc0² + 4 α_L δ ν ζ / Ω),   α_L = 1.25643,   δ = 1 + a1 Γ/ν
"""

from __future__ import annotations

import numba
import numpy as np
import numpy.typing as npt

__all__ = [
    "LAMB_OSEEN_ALPHA",
    "induced_velocity_segments",
    "lifting_line_step_mean_velocity",
    "squire_core_radius",
    "vatistas_swirl_velocity",
]

Array = npt.NDArray[np.float64]

#: Lamb–Oseen constant α_L (the core radius at peak swirl r_c = sqrt(4 α_L ν t)). [-]
LAMB_OSEEN_ALPHA = 1.25643


def squire_core_radius(
    age_rad: Array | float,
    initial_core_m: float,
    circulation_m2_s: Array | float,
    omega_rad_s: float,
    *,
    kinematic_viscosity_m2_s: float = 1.5e-5,
    turbulent_coefficient: float = 1.0e-4,
) -> Array:
    """Viscous core radius of a tip vortex after the Squire/Bhagwat–Leishman growth law.

    Parameters
    ----------
    age_rad : array_like
        Wake age ζ (azimuth travelled by the rotor since the element was shed). [rad]
    initial_core_m : float
        Core radius at ζ = 0, rc0. [m]
    circulation_m2_s : array_like
        Vortex circulation Γ (absolute value is used). [m²/s]
    omega_rad_s : float
        Rotor speed Ω. [rad/s]
    kinematic_viscosity_m2_s : float
        ν. [m²/s]
    turbulent_coefficient : float
        a1 in the eddy-viscosity factor δ = 1 + a1 |Γ|/ν. [-]

    Returns
    -------
    ndarray
        rc(ζ) = sqrt(rc0² + 4 α_L δ ν ζ/Ω). [m]

    References
    ----------
    Bhagwat, M. J., Leishman, J. G., AHS 58th Forum, 2002; Leishman, Principles of Helicopter Aerodynamics,
    2nd ed.,
    Cambridge University Press 2006, §10.7.
    """
    if initial_core_m <= 0.0:
        raise ValueError(f"initial_core_m = {initial_core_m!r} must be > 0 [m]")
    zeta = np.maximum(np.asarray(age_rad, dtype=float), 0.0)
    delta = (
        1.0
        + turbulent_coefficient * np.abs(np.asarray(circulation_m2_s, dtype=float)) / kinematic_viscosity_m2_s
    )
    return np.sqrt(
        initial_core_m**2 + 4.0 * LAMB_OSEEN_ALPHA * delta * kinematic_viscosity_m2_s * zeta / omega_rad_s
    )


def vatistas_swirl_velocity(radius_m: Array, circulation_m2_s: float, core_radius_m: float) -> Array:
    """Swirl velocity of an infinite straight Vatistas n = 2 vortex, v_θ = Γ r / (2π sqrt(rc⁴ + r⁴)). [m/s]

    References
    ----------
    Vatistas, G. H., Kozel, V., Mih, W. C., "A simpler model for concentrated vortices", Experiments in
    Fluids 11,
    1991, eq. (3) with n = 2.
    """
    r = np.asarray(radius_m, dtype=float)
    return circulation_m2_s * r / (2.0 * np.pi * np.sqrt(core_radius_m**4 + r**4))


def _induced_kernel_py(
    points: Array,
    ax: Array,
    ay: Array,
    az: Array,
    r0x: Array,
    r0y: Array,
    r0z: Array,
    inv_l2: Array,
    g4pi: Array,
    rc4: Array,
    out: Array,
) -> None:
    # Segment data in separate contiguous arrays (start point A, r0 = B − A, 1/|r0|², Γ/4π, rc⁴) and an
    # inner loop without branches: with fastmath and the numpy error model LLVM vectorises it (AVX2).
    n_p = points.shape[0]
    n_s = ax.shape[0]
    for i in numba.prange(n_p):
        px = points[i, 0]
        py = points[i, 1]
        pz = points[i, 2]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for j in range(n_s):
            r1x = px - ax[j]
            r1y = py - ay[j]
            r1z = pz - az[j]
            r2x = r1x - r0x[j]
            r2y = r1y - r0y[j]
            r2z = r1z - r0z[j]
            cx = r1y * r2z - r1z * r2y
            cy = r1z * r2x - r1x * r2z
            cz = r1x * r2y - r1y * r2x
            i1 = 1.0 / (np.sqrt(r1x * r1x + r1y * r1y + r1z * r1z) + 1e-12)
            i2 = 1.0 / (np.sqrt(r2x * r2x + r2y * r2y + r2z * r2z) + 1e-12)
            dot = r0x[j] * (r1x * i1 - r2x * i2) + r0y[j] * (r1y * i1 - r2y * i2) + r0z[j] * (r1z * i1 - r2z * i2)
            h2 = (cx * cx + cy * cy + cz * cz) * inv_l2[j]
            f = g4pi[j] * dot * inv_l2[j] / np.sqrt(rc4[j] + h2 * h2)
            ux += f * cx
            uy += f * cy
            uz += f * cz
        out[i, 0] += ux
        out[i, 1] += uy
        out[i, 2] += uz


_induced_kernel = numba.njit(parallel=True, fastmath=True, cache=True, error_model="numpy")(_induced_kernel_py)
_induced_kernel_serial = numba.njit(parallel=False, fastmath=True, cache=True, error_model="numpy")(
    _induced_kernel_py
)

#: Below this many point–segment interactions the serial kernel is used (thread start-up costs more). [-]
PARALLEL_THRESHOLD = 2_000_000


def induced_velocity_segments(
    points_m: Array, start_m: Array, end_m: Array, circulation_m2_s: Array, core_radius_m: Array
) -> Array:
    """Velocity induced at points by straight vortex segments with Vatistas n = 2 cores.

    Parameters
    ----------
    points_m : ndarray (N, 3)
        Evaluation points. [m]
    start_m, end_m : ndarray (M, 3)
        Segment end points A and B; the circulation Γ points from A to B (right-hand rule). [m]
    circulation_m2_s : ndarray (M,)
        Γ of each segment. [m²/s]
    core_radius_m : ndarray (M,)
        Core radius rc of each segment, > 0. [m]

    Returns
    -------
    ndarray (N, 3)
        Induced velocity. [m/s]
    """
    p = np.ascontiguousarray(points_m, dtype=np.float64).reshape(-1, 3)
    a = np.ascontiguousarray(start_m, dtype=np.float64).reshape(-1, 3)
    b = np.ascontiguousarray(end_m, dtype=np.float64).reshape(-1, 3)
    g = np.ascontiguousarray(circulation_m2_s, dtype=np.float64).reshape(-1)
    rc = np.ascontiguousarray(core_radius_m, dtype=np.float64).reshape(-1)
    if not (a.shape == b.shape and a.shape[0] == g.shape[0] == rc.shape[0]):
        raise ValueError(
            f"segment arrays disagree: start {a.shape}, end {b.shape}, circulation {g.shape}, core {rc.shape}"
        )
    if rc.size and float(rc.min()) <= 0.0:
        raise ValueError(f"core_radius_m must be > 0, got min {float(rc.min())!r}")
    out = np.zeros_like(p)
    r0 = b - a
    l2 = np.einsum("ij,ij->i", r0, r0)
    # segments of zero strength (tip chains before roll-up, an absent second vortex) or of zero length
    # add nothing: they are dropped before the sum
    live = (g != 0.0) & (l2 >= 1e-24)
    if not live.all():
        a, r0, l2, g, rc = a[live], r0[live], l2[live], g[live], rc[live]
    if p.shape[0] and a.shape[0]:
        args = (
            *(np.ascontiguousarray(x) for x in (a[:, 0], a[:, 1], a[:, 2], r0[:, 0], r0[:, 1], r0[:, 2])),
            1.0 / l2,
            g / (4.0 * np.pi),
            rc**4,
            out,
        )
        if p.shape[0] * a.shape[0] >= PARALLEL_THRESHOLD:
            _induced_kernel(p, *args)
        else:
            _induced_kernel_serial(p, *args)
    return out


def lifting_line_step_mean_velocity(
    points_m: Array, edges_m: Array, circulation_m2_s: Array, core_radius_m: float
) -> Array:
    """Mean over one time step of the velocity that moving lifting lines induce along marker paths.

    A blade's bound vortex sweeps 1–2 chords past a wake marker in one wake step near the tip, so its
    induction on the marker is an impulse that the ends of the step do not sample: the trapezoidal rule over
    the sub-steps of the blade loads is the mean that the marker convection needs,

        v̄ = (1/M) [½ v(t_0) + v(t_1) + … + v(t_{M−1}) + ½ v(t_M)],

    with v(t_m) the Biot–Savart velocity (``induced_velocity_segments``, Vatistas n = 2 core) of the
    bound-vortex segments at t_m at the marker positions at t_m.

    Parameters
    ----------
    points_m : ndarray (M + 1, n_p, 3)
        Marker positions at the M + 1 instants t_0 … t_M. [m]
    edges_m : ndarray (M + 1, n_b, n_r + 1, 3)
        Panel edges of the lifting lines (quarter-chord lines) at the same instants. [m]
    circulation_m2_s : ndarray (M + 1, n_b, n_r)
        Bound circulation of each panel at the same instants. [m²/s]
    core_radius_m : float
        Core radius of the bound-vortex segments. [m]

    Returns
    -------
    ndarray (n_p, 3)
        Step-mean induced velocity at the markers. [m/s]
    """
    p = np.asarray(points_m, dtype=float)
    e = np.asarray(edges_m, dtype=float)
    g = np.asarray(circulation_m2_s, dtype=float)
    n_t = p.shape[0]
    if n_t < 2 or e.shape[0] != n_t or g.shape[0] != n_t or g.shape[1:] != e.shape[1:-2] + (e.shape[-2] - 1,):
        raise ValueError(
            f"lifting_line_step_mean_velocity: points {p.shape}, edges {e.shape} and circulation {g.shape} "
            "must share the first axis (≥ 2 instants) and match panels to edges"
        )
    weights = np.full(n_t, 1.0 / (n_t - 1))
    weights[[0, -1]] *= 0.5
    out = np.zeros(p.shape[1:])
    for w, p_m, e_m, g_m in zip(weights, p, e, g, strict=True):
        out += w * induced_velocity_segments(
            p_m,
            e_m[:, :-1].reshape(-1, 3),
            e_m[:, 1:].reshape(-1, 3),
            g_m.reshape(-1),
            np.full(g_m.size, float(core_radius_m)),
        )
    return out
