"""g2o pose graphs: ``VERTEX_SE3:QUAT`` per frame, odometry and loop ``EDGE_SE3:QUAT`` edges.

An edge ``EDGE_SE3:QUAT i j x y z qx qy qz qw I`` measures the pose of vertex ``j`` in the
frame of vertex ``i`` (``T_i^-1 T_j``), followed by the 21 upper-triangular entries of its 6x6
information matrix, translation first. A loop closure's ``relative_pose`` is
``T_match_query``, so it becomes the edge ``match -> query``. Its information is the base
information scaled by the verifier's fitness, so an optimiser trusts a closure with many
inliers more than a marginal one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from seqlpd.errors import DataError, InputError
from seqlpd.export.common import atomic_write_text, check_pose, check_poses, from_quat, to_quat
from seqlpd.types import Closure

_IU = np.triu_indices(6)


def information(fitness: float, *, translation: float = 100.0, rotation: float = 1000.0
                ) -> np.ndarray:
    """Diagonal 6x6 information of an edge, scaled by ``fitness`` in (0, 1]."""
    if not np.isfinite(fitness) or fitness <= 0:
        raise InputError(f"g2o: fitness must be a positive number, got {fitness}")
    return np.diag([translation] * 3 + [rotation] * 3) * float(fitness)


def _se3(t: np.ndarray) -> str:
    q = to_quat(t[:3, :3])
    return " ".join(f"{v:.9g}" for v in (*t[:3, 3], *q))


def _edge(i: int, j: int, t: np.ndarray, info: np.ndarray) -> str:
    return f"EDGE_SE3:QUAT {i} {j} {_se3(t)} " + " ".join(f"{v:.9g}" for v in info[_IU])


def _informations(info: np.ndarray | None, n: int, what: str) -> np.ndarray | None:
    """``info`` as ``(n, 6, 6)``: one matrix for every edge, or one per edge."""
    if info is None:
        return None
    a = np.asarray(info, dtype=np.float64)
    if a.shape == (6, 6):
        a = np.broadcast_to(a, (n, 6, 6))
    if a.shape != (n, 6, 6) or not np.isfinite(a).all():
        raise InputError(f"g2o: {what} must be one finite 6x6 matrix or one per edge "
                         f"({n}, 6, 6), got shape {np.shape(info)}")
    return a


def write_g2o(path: str | Path, closures: Sequence[Closure], poses: np.ndarray | None = None,
              *, odometry_information: np.ndarray | None = None,
              loop_information: np.ndarray | None = None) -> Path:
    """Write a pose graph (atomically).

    With ``poses`` (``(N, 4, 4)`` sensor-to-world, e.g. from odometry) the graph gets one vertex
    per frame and an odometry edge between consecutive frames; without, only the loop edges
    (of closures that are accepted and carry a relative pose) are written.
    ``odometry_information`` and ``loop_information`` (translation first) are one 6x6 matrix
    for every edge of their kind or one per edge; by default each edge gets
    :func:`information` of its fitness (1 for odometry).
    """
    lines = []
    if poses is not None:
        p = check_poses(poses, what="g2o poses")
        lines += [f"VERTEX_SE3:QUAT {i} {_se3(t)}" for i, t in enumerate(p)]
        odo = _informations(odometry_information, max(len(p) - 1, 0), "odometry_information")
        lines += [_edge(i, i + 1, np.linalg.inv(p[i]) @ p[i + 1],
                        information(1.0) if odo is None else odo[i])
                  for i in range(len(p) - 1)]
        lines.append("FIX 0")
    kept = [(c, c.relative_pose) for c in closures
            if c.accepted and c.relative_pose is not None]
    loop = _informations(loop_information, len(kept), "loop_information")
    for k, (c, rel) in enumerate(kept):
        t = check_pose(rel, what=f"closure {c.query}->{c.match}")
        fit = getattr(c, "fitness", None)
        info = information(1.0 if fit is None else fit) if loop is None else loop[k]
        lines.append(_edge(c.match, c.query, t, info))
    return atomic_write_text(path, "\n".join(lines) + "\n")


@dataclass(frozen=True)
class G2OGraph:
    """What :func:`read_g2o` found: vertex poses and edges with their information."""

    vertices: dict[int, np.ndarray]
    edges: list[tuple[int, int, np.ndarray, np.ndarray]]


def read_g2o(path: str | Path) -> G2OGraph:
    """Parse ``VERTEX_SE3:QUAT`` and ``EDGE_SE3:QUAT`` lines (other tags are ignored)."""
    path = Path(path)
    vertices: dict[int, np.ndarray] = {}
    edges = []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        tok = line.split()
        if not tok:
            continue
        try:
            if tok[0] == "VERTEX_SE3:QUAT":
                vertices[int(tok[1])] = _pose(tok[2:9])
            elif tok[0] == "EDGE_SE3:QUAT":
                if len(tok) != 31:
                    raise ValueError(f"{len(tok)} fields, expected 31")
                info = np.zeros((6, 6))
                info[_IU] = np.asarray(tok[10:31], dtype=np.float64)
                info = info + np.triu(info, 1).T
                edges.append((int(tok[1]), int(tok[2]), _pose(tok[3:10]), info))
        except ValueError as exc:
            raise DataError(f"{path}: line {n} ({tok[0]}) is malformed: {exc}") from exc
    return G2OGraph(vertices, edges)


def _pose(tok: Sequence[str]) -> np.ndarray:
    v = np.asarray(tok, dtype=np.float64)
    t = np.eye(4)
    t[:3, :3] = from_quat(v[3:7])
    t[:3, 3] = v[:3]
    return t
