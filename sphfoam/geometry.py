"""Particles from ``system/particleDict``: fluid blocks on a regular lattice of
spacing d0, walls from polylines or solid boxes with their dummy layers.

Conventions (docs/cases.md §0):

* Wall particles sit *on* the wall line, every d0 (segments are divided into
  whole numbers of intervals). Dummy layers are offset by d0, 2d0, ... to the
  ``dummySide`` of the walking direction, each layer extended by its own depth at
  both ends so that corners are filled.
* A fluid block fills the lattice points ``min + (i, j) d0`` inside it; a point
  closer than d0/2 to a wall or dummy particle is dropped. A tank wall at y = 0
  and a block from y = 0 to 1.04 m with d0 = 0.04 m thus gives 26 fluid rows at
  y = d0 ... 26 d0, i.e. a water depth of 1.04 m above the wall particles.
* Every particle has the same mass m = rho0 / sum_j W(|r_j|) over a full regular
  lattice, so an interior particle of the initial lattice has exactly rho0.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .config.models import BoxWall, ParticleDict, PolylineWall
from .errors import CaseError
from .particles import DUMMY, FLUID, WALL, ParticleSet

# A run holds about 30 pairs per particle with some ten arrays of 8 bytes each
# (pair geometry, kernel values and gradients, the PPE matrix): 2-3 kB per
# particle, so 10 million particles need some 25 GB.
MAX_FLUID_PARTICLES = 10_000_000


def fluid_lattice_count(pd: ParticleDict) -> int:
    """Lattice points of the fluid blocks before the walls' clearance removes any."""
    return sum((int(round((b.max[0] - b.min[0]) / pd.d0)) + 1) * (int(round((b.max[1] - b.min[1]) / pd.d0)) + 1)
               for b in pd.fluid.values())


def _polyline_particles(points, d0, layers, side):
    pts = np.asarray(points, dtype=float)
    walls, dummies, segs = [], [], []
    for a, b in zip(pts[:-1], pts[1:]):
        L = float(np.hypot(*(b - a)))
        if L == 0:
            continue
        t = (b - a) / L
        nrm = np.array([-t[1], t[0]]) if side == "left" else np.array([t[1], -t[0]])
        n = max(1, int(round(L / d0)))
        s = L / n
        k = np.arange(n + 1)
        walls.append(a + np.outer(k * s, t))
        for lay in range(1, layers + 1):
            kk = np.arange(-lay, n + lay + 1)
            dummies.append(a + lay * d0 * nrm + np.outer(kk * s, t))
        segs.append((a, b, nrm))
    return walls, dummies, segs


def _box_outline(box: BoxWall):
    (x0, y0), (x1, y1) = box.min, box.max
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]  # CCW: inside is on the left


def _signed_side(points, segs):
    """Signed distance to the nearest segment, > 0 on its dummy side."""
    best = np.full(len(points), np.inf)
    sign = np.ones(len(points))
    for a, b, nrm in segs:
        ab = b - a
        tpar = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
        foot = a + np.outer(tpar, ab)
        d = np.hypot(*(points - foot).T)
        closer = d < best - 1e-12
        best[closer] = d[closer]
        sign[closer] = np.sign((points[closer] - foot[closer]) @ nrm + 1e-15)
    return best * sign


def _dedupe(points, tol):
    """Drop points closer than tol to an earlier point (order = priority)."""
    if len(points) == 0:
        return np.zeros(len(points), dtype=bool)
    tree = cKDTree(points)
    keep = np.ones(len(points), dtype=bool)
    for i, j in sorted(tree.query_pairs(tol)):
        if keep[i] and keep[j]:
            keep[j] = False
    return keep


def lattice_mass(rho0: float, d0: float, kernel) -> float:
    """m such that a particle in a full regular lattice has density rho0."""
    reach = int(np.ceil(kernel.support / d0)) + 1
    g = np.arange(-reach, reach + 1) * d0
    X, Y = np.meshgrid(g, g)
    w, _ = kernel.evaluate(np.hypot(X, Y).ravel())
    return rho0 / float(w.sum())


def _wall_particles(spec, d0):
    if isinstance(spec, PolylineWall):
        return _polyline_particles(spec.points, d0, spec.dummyLayers, spec.dummySide)
    return _polyline_particles(_box_outline(spec), d0, spec.dummyLayers, "left")


def _group(specs, d0, static_segs=None):
    """Wall and dummy particles of a group of walls, deduplicated within the group.
    With ``static_segs``, particles inside the static solid (on or behind its wall
    line) are dropped: a moving wall slides over the static one, it does not overlap it."""
    wall_pts, dummy_pts, segs = [], [], []
    for spec in specs:
        w, d, s = _wall_particles(spec, d0)
        wall_pts += w
        dummy_pts += d
        segs += s
    W = np.vstack(wall_pts) if wall_pts else np.zeros((0, 2))
    D = np.vstack(dummy_pts) if dummy_pts else np.zeros((0, 2))
    if len(D) and segs:
        D = D[_signed_side(D, segs) > 0.25 * d0]  # never behind-the-wall on the fluid side
    B = np.vstack([W, D])
    bkind = np.r_[np.full(len(W), WALL), np.full(len(D), DUMMY)]
    keep = _dedupe(B, 0.5 * d0)
    B, bkind = B[keep], bkind[keep]
    if static_segs and len(B):
        out = _signed_side(B, static_segs) < -0.25 * d0
        B, bkind = B[out], bkind[out]
    return B, bkind, segs


def build_particles(pd: ParticleDict, rho0: float, kernel) -> ParticleSet:
    """All particles of ``particleDict``. Walls with a ``motion`` form moving
    bodies 0, 1, ... in their order in the dictionary (``ParticleSet.body``)."""
    d0 = pd.d0
    n_lattice = fluid_lattice_count(pd)
    if n_lattice > MAX_FLUID_PARTICLES:
        raise CaseError("system/particleDict", "d0",
                        f"d0 = {d0:g} m fills the fluid blocks with about {n_lattice:.3g} particles, more than "
                        f"{MAX_FLUID_PARTICLES:.0e} (2-3 kB each in a run); choose a larger d0")
    static = [w for w in pd.walls.values() if w.motion is None]
    moving = [w for w in pd.walls.values() if w.motion is not None]
    B, bkind, segs = _group(static, d0)
    body = np.full(len(B), -1, dtype=np.int64)
    for b, spec in enumerate(moving):
        Bm, km, sm = _group([spec], d0, static_segs=segs)
        B, bkind = np.vstack([B, Bm]), np.r_[bkind, km]
        body = np.r_[body, np.full(len(Bm), b, dtype=np.int64)]
        segs = segs + sm

    fluid, vel = [], []
    for blk in pd.fluid.values():
        nx = int(round((blk.max[0] - blk.min[0]) / d0))
        ny = int(round((blk.max[1] - blk.min[1]) / d0))
        gx = blk.min[0] + d0 * np.arange(nx + 1)
        gy = blk.min[1] + d0 * np.arange(ny + 1)
        X, Y = np.meshgrid(gx, gy)
        P = np.c_[X.ravel(), Y.ravel()]
        fluid.append(P)
        vel.append(np.tile(blk.velocity, (len(P), 1)))
    F = np.vstack(fluid)
    U = np.vstack(vel)
    if len(B):
        dist, _ = cKDTree(B).query(F)
        ok = dist > pd.wallClearanceByD0 * d0
        if segs:
            ok &= _signed_side(F, segs) < 0.0
        F, U = F[ok], U[ok]
    keep = _dedupe(F, 0.5 * d0)
    F, U = F[keep], U[keep]
    if len(F) == 0:
        raise CaseError("system/particleDict", "fluid",
                        f"no fluid particle: {n_lattice} lattice point(s) of spacing d0 = {d0:g} m in the fluid "
                        f"blocks, none farther than wallClearanceByD0 d0 from a wall and on its fluid side")
    if pd.jitterByD0 > 0.0:
        F = F + np.random.default_rng(pd.seed).uniform(-1.0, 1.0, F.shape) * pd.jitterByD0 * d0

    x = np.vstack([F, B])
    kind = np.r_[np.full(len(F), FLUID), bkind].astype(np.int64)
    body = np.r_[np.full(len(F), -1, dtype=np.int64), body]
    n = len(x)
    m = np.full(n, lattice_mass(rho0, d0, kernel))
    u = np.zeros((n, 2))
    u[: len(F)] = U
    return ParticleSet(
        x=np.ascontiguousarray(x), u=u, p=np.zeros(n), rho=np.full(n, rho0), m=m,
        kind=kind, id=np.arange(n, dtype=np.int64), body=body,
    )
