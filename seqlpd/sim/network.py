"""A procedural road network: a jittered grid of intersections joined by gently curved roads."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

Node = tuple[int, int]
Edge = tuple[Node, Node]


@dataclass
class RoadNetwork:
    """Intersections ``nodes[(i, j)] -> (x, y)`` and roads ``edges[(a, b)] -> polyline``.

    Edge keys are stored with ``a < b``; :meth:`leg` gives the polyline in either direction.
    """

    nodes: dict[Node, np.ndarray]
    edges: dict[Edge, np.ndarray]

    def neighbours(self, n: Node) -> list[Node]:
        """Intersections joined to ``n`` by a road, in a fixed order."""
        out = [b for (a, b) in self.edges if a == n] + [a for (a, b) in self.edges if b == n]
        return sorted(out)

    def leg(self, a: Node, b: Node) -> np.ndarray:
        """Polyline of the road from ``a`` to ``b``."""
        if (a, b) in self.edges:
            return self.edges[(a, b)]
        if (b, a) in self.edges:
            return self.edges[(b, a)][::-1]
        raise KeyError(f"no road between intersections {a} and {b}")

    def polylines(self) -> list[np.ndarray]:
        """All road centrelines."""
        return [self.edges[k] for k in sorted(self.edges)]


def _connected(nodes: list[Node], edges: set[Edge]) -> bool:
    adj: dict[Node, list[Node]] = {n: [] for n in nodes}
    for a, b in edges:
        adj[a].append(b)
        adj[b].append(a)
    seen = {nodes[0]}
    queue = deque([nodes[0]])
    while queue:
        for m in adj[queue.popleft()]:
            if m not in seen:
                seen.add(m)
                queue.append(m)
    return len(seen) == len(nodes)


def build_network(rng: np.random.Generator, nx: int, ny: int, block: tuple[float, float],
                  drop_fraction: float = 0.15, protected: frozenset[Edge] = frozenset(),
                  curve: float = 8.0) -> RoadNetwork:
    """A grid of ``nx`` by ``ny`` intersections with block sizes drawn from ``block`` (m).

    About ``drop_fraction`` of the roads are removed, never a ``protected`` one, never leaving
    a dead end or a disconnected part, so every route can keep driving and loops remain.
    """
    xs = np.concatenate([[0.0], np.cumsum(rng.uniform(*block, nx - 1))])
    ys = np.concatenate([[0.0], np.cumsum(rng.uniform(*block, ny - 1))])
    jitter = 0.08 * block[0]
    nodes = {(i, j): np.array([xs[i] + rng.uniform(-jitter, jitter),
                               ys[j] + rng.uniform(-jitter, jitter)])
             for i in range(nx) for j in range(ny)}
    edges: set[Edge] = set()
    for i in range(nx):
        for j in range(ny):
            if i + 1 < nx:
                edges.add(((i, j), (i + 1, j)))
            if j + 1 < ny:
                edges.add(((i, j), (i, j + 1)))
    order = sorted(edges)
    rng.shuffle(order)
    n_drop = int(drop_fraction * len(order))
    node_list = sorted(nodes)
    for e in order:
        if n_drop == 0:
            break
        if e in protected:
            continue
        trial = edges - {e}
        deg_a = sum(1 for x in trial if e[0] in x)
        deg_b = sum(1 for x in trial if e[1] in x)
        if deg_a >= 2 and deg_b >= 2 and _connected(node_list, trial):
            edges = trial
            n_drop -= 1
    polys = {}
    for a, b in sorted(edges):
        pa, pb = nodes[a], nodes[b]
        # a quadratic Bezier bulge makes roads curve gently between intersections
        mid = 0.5 * (pa + pb)
        v = pb - pa
        nrm = np.array([-v[1], v[0]]) / (np.linalg.norm(v) + 1e-9)
        ctrl = mid + nrm * rng.uniform(-curve, curve)
        s = np.linspace(0, 1, 41)[:, None]
        polys[(a, b)] = (1 - s) ** 2 * pa + 2 * (1 - s) * s * ctrl + s ** 2 * pb
    return RoadNetwork(nodes, polys)
