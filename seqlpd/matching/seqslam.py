"""SeqSLAM-style local sequence matching (Milford and Wyeth, 2012, after OpenSeqSLAM).

For a query made of the last ``ds`` descriptors of a stream:

1. the difference matrix holds L2 distances between database rows and query columns;
2. local contrast enhancement normalises each entry by the mean and standard deviation of
   the ``contrast_window`` database rows around it (per query column);
3. straight trajectories ending at each candidate row are scored, for velocities
   ``vmin..vmax`` in ``vstep`` steps, and for their negatives when ``reverse`` is on, so a road
   driven the other way is recognised too;
4. each trajectory's value is its mean enhanced difference (its newest step, the candidate,
   weighted ``1 + end_weight``); with ``min_length`` the trailing
   sub-trajectories of ``min_length..ds`` steps are scored as well and the best one counts,
   which lets the first frames of a revisit match before a full window lies inside it.

The decision score (higher is more confident) is chosen by ``decision``: ``enhanced`` is minus
the best trajectory value; ``raw`` is minus the mean raw distance along that trajectory;
``margin`` is how far the best candidate beats the best one outside ``uniqueness_window``
rows around it (OpenSeqSLAM's uniqueness test, as a difference since enhanced values can be
negative).

With a descriptor's own distance (``distance_fn``, e.g. Scan Context's column-shift search),
the distances are the cost. A query step stays in the window for several frames and meets
mostly the same database rows each time, so each (step, row) distance is computed once and
remembered while the step is among the ``MEMO_STEPS`` most recent ones. A pairwise distance
is a function of the pair, so a remembered one is the one that would be computed again.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from seqlpd.core.component import Params
from seqlpd.core.matcher import Matcher
from seqlpd.types import Candidate

#: query steps whose distances to database rows are remembered (the newest ones)
MEMO_STEPS = 64


class SeqSLAMParams(Params):
    """Parameters of :class:`SeqSLAM`."""

    ds: int = Field(10, ge=1, description="sequence length in frames")
    vmin: float = Field(0.8, gt=0, description="slowest relative velocity searched")
    vmax: float = Field(1.2, gt=0, description="fastest relative velocity searched")
    vstep: float = Field(0.1, gt=0)
    reverse: bool = Field(True, description="also search negative velocities")
    contrast_window: int = Field(10, ge=0, description="R: rows of local contrast; 0 = off")
    min_length: int | None = Field(None, ge=1, description="shortest trailing sub-sequence "
                                   "scored (partial sequences); None = ds only")
    uniqueness_window: int | None = Field(None, ge=0, description="rows around the best match "
                                          "excluded from the uniqueness test; None = ds")
    decision: Literal["enhanced", "raw", "margin"] = "enhanced"
    end_weight: float = Field(0.0, ge=0, description="extra weight of the trajectory's newest "
                              "step (the candidate itself) in its mean: 0 weighs all steps "
                              "alike; more pins the match to the frame that looks most alike")
    exclude_recent: int = Field(50, ge=0)
    spacing: float | None = Field(None, gt=0, description="metres between the sequence's "
                                  "steps (needs poses: one config serves any frame spacing, "
                                  "and a stopped vehicle does not fill the window); None: "
                                  "steps are frames")
    max_frames: int = Field(200, ge=1, description="with spacing: recent frames handed to "
                            "the matcher, at most (the window in frames)")

    @model_validator(mode="after")
    def _check(self) -> SeqSLAMParams:
        if self.vmin > self.vmax:
            raise ValueError(f"vmin ({self.vmin}) must not exceed vmax ({self.vmax})")
        if self.min_length is not None and self.min_length > self.ds:
            raise ValueError(f"min_length ({self.min_length}) must not exceed ds ({self.ds})")
        return self


class SeqSLAM(Matcher[SeqSLAMParams]):
    """Local sequence matching with contrast enhancement and a velocity search."""

    name = "seqslam"

    @property
    def window(self) -> int:
        """The query sequence length: ``ds`` frames, or with ``spacing`` at most
        ``max_frames`` recent frames (the steps are picked from them by distance)."""
        return self.params.ds if self.params.spacing is None else self.params.max_frames

    @property
    def needs_travelled(self) -> bool:
        """True when the sequence is measured in metres (``spacing`` set)."""
        return self.params.spacing is not None

    def velocities(self) -> np.ndarray:
        """The signed velocities searched."""
        p = self.params
        fwd = np.arange(p.vmin, p.vmax + 1e-9, p.vstep)
        return np.concatenate([fwd, -fwd]) if p.reverse else fwd

    def _fit(self, database: np.ndarray) -> None:
        """Keep the database (in stream order) and its squared norms."""
        self.db = database
        self._sq = np.einsum("ij,ij->i", self.db, self.db)
        self.db_sq = self._sq
        # rows may have changed: forget every remembered distance (extend keeps old rows)
        self._memo: OrderedDict[bytes, dict[int, float]] = OrderedDict()

    def _extend(self, database: np.ndarray, old: int) -> None:
        """Norms of the new rows only, into a buffer that grows geometrically."""
        n = len(database)
        if n > len(self._sq):
            grown = np.empty(max(n, 2 * len(self._sq), 1024), dtype=self._sq.dtype)
            grown[:old] = self._sq[:old]
            self._sq = grown
        new = database[old:]
        self._sq[old:n] = np.einsum("ij,ij->i", new, new)
        self.db = database
        self.db_sq = self._sq[:n]

    def _match(self, query: np.ndarray, *, limit: int, candidates: np.ndarray | None,
               k: int) -> tuple[tuple[Candidate, ...], float]:
        """Score trajectories ending at every allowed candidate row; best first."""
        p = self.params
        cand = np.arange(limit) if candidates is None else candidates
        vel = self.velocities()
        if p.spacing is None:
            q = query[-p.ds:]
            steps = np.arange(q.shape[0] - 1, -1, -1)  # steps back from the newest frame
            offsets = np.rint(vel[:, None] * steps[None, :]).astype(np.int64)  # (V, T)
            idx = cand[:, None, None] - offsets[None]  # (C, V, T)
            valid = (idx >= 0) & (idx < limit)
        else:
            q, idx, valid = self._metre_trajectories(query, cand, vel, limit)
        if not valid.any():
            return (), -np.inf
        enhanced, raw = self._differences(q, np.where(valid, idx, 0), valid, limit)
        value = self._trajectory_values(enhanced, valid)  # (C, V)
        best_v = np.argmin(value, axis=1)
        cand_value = value[np.arange(cand.size), best_v]
        order = np.argsort(cand_value, kind="stable")
        finite = order[np.isfinite(cand_value[order])]
        if finite.size == 0:
            return (), -np.inf
        top = finite[:k]
        cands = tuple(Candidate(int(cand[c]), float(cand_value[c]), bool(vel[best_v[c]] < 0))
                      for c in top)
        b = finite[0]
        score = self._decision(cand, cand_value, b, raw[b, best_v[b]], valid[b, best_v[b]])
        return cands, score

    def _metre_trajectories(self, query: np.ndarray, cand: np.ndarray, vel: np.ndarray,
                            limit: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Query steps ``spacing`` metres apart and, for each candidate and velocity, the
        database entry nearest each step's distance along the map (``(C, V, T)``)."""
        p = self.params
        assert p.spacing is not None and self.travelled is not None
        qt = self.query_travelled
        assert qt is not None
        back = np.arange(p.ds - 1, -1, -1) * p.spacing  # metres back, oldest step first
        targets = qt[-1] - back
        keep = targets >= qt[0] - 0.5 * p.spacing  # steps inside the given history
        q_rows = np.clip(np.searchsorted(qt, targets[keep]), 0, len(qt) - 1)
        near = np.abs(qt[q_rows] - targets[keep]) <= 0.5 * p.spacing
        q_rows = q_rows[near]
        back = back[keep][near]
        dt = self.travelled[:limit]
        want = dt[cand][:, None, None] - vel[None, :, None] * back[None, None, :]  # (C, V, T)
        idx = np.clip(np.searchsorted(dt, want), 0, max(limit - 1, 0))
        prev = np.clip(idx - 1, 0, max(limit - 1, 0))
        idx = np.where(np.abs(dt[prev] - want) < np.abs(dt[idx] - want), prev, idx)
        valid = np.abs(dt[idx] - want) <= 0.5 * p.spacing * np.maximum(np.abs(vel), 1.0
                                                                          )[None, :, None]
        idx[:, :, -1], valid[:, :, -1] = cand[:, None], True  # the trajectory ends at c
        return query[q_rows], idx, valid

    def _differences(self, q: np.ndarray, idx: np.ndarray, valid: np.ndarray,
                     limit: int) -> tuple[np.ndarray, np.ndarray]:
        """Enhanced and raw differences at every trajectory point, ``(C, V, T)`` each (0 where
        ``valid`` is False).

        Each query step needs only the rows that trajectories visit at that step. Where those
        rows overlap little across steps (candidates spread over a large map), each step is
        compared with its own rows, up to T times fewer distances than every visited row
        against every step; otherwise one comparison of all visited rows serves all steps.
        """
        h = self.params.contrast_window // 2
        steps = [np.unique(idx[..., t][valid[..., t]]) for t in range(q.shape[0])]
        union = np.unique(np.concatenate(steps))
        enhanced, raw = np.zeros(idx.shape), np.zeros(idx.shape)
        if sum(r.size for r in steps) >= 0.75 * union.size * len(steps):
            at, enh = self._row_differences(q, union, h, limit)
            pos = np.searchsorted(union, idx)
            for t in range(q.shape[0]):
                sel = valid[..., t]
                raw[..., t][sel] = at[pos[..., t][sel], t]
                enhanced[..., t][sel] = enh[pos[..., t][sel], t]
            return enhanced, raw
        for t, rows in enumerate(steps):
            if rows.size == 0:
                continue
            sel = valid[..., t]
            at, enh = self._row_differences(q[t:t + 1], rows, h, limit)
            pos = np.searchsorted(rows, idx[..., t][sel])
            raw[..., t][sel] = at[pos, 0]
            enhanced[..., t][sel] = enh[pos, 0]
        return enhanced, raw

    def _row_differences(self, q: np.ndarray, rows: np.ndarray, h: int,
                         limit: int) -> tuple[np.ndarray, np.ndarray]:
        """Raw and contrast-enhanced differences ``(R, L)`` between sorted ``rows`` and the
        ``(L, D)`` query steps ``q``; the contrast window spans ``h`` rows on either side."""
        span = np.arange(-h, h + 1)
        need = np.unique(np.clip(rows[:, None] + span[None], 0, limit - 1))
        if self.distance_fn is not None:
            dist = self._pair_distances(need, q)
        else:
            q_sq = np.einsum("ij,ij->i", q, q)
            d2 = self.db_sq[need, None] - 2.0 * (self.db[need] @ q.T) + q_sq[None]
            dist = np.sqrt(np.maximum(d2, 0.0))  # (len(need), L)
        at_rows = dist[np.searchsorted(need, rows)]
        if h == 0:
            return at_rows, at_rows
        win = rows[:, None] + span[None]
        inside = (win >= 0) & (win < limit)
        w = dist[np.searchsorted(need, np.clip(win, 0, limit - 1))]  # (R, 2h+1, L)
        cnt = inside.sum(1)[:, None]
        mean = (w * inside[..., None]).sum(1) / cnt
        var = (((w - mean[:, None]) ** 2) * inside[..., None]).sum(1) / cnt
        return at_rows, (at_rows - mean) / (np.sqrt(var) + 1e-6)

    def _pair_distances(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``distance_fn`` between database ``rows`` and query steps ``q``, ``(R, L)``,
        each pair computed once while its step is among the ``MEMO_STEPS`` newest."""
        assert self.distance_fn is not None
        out = np.empty((rows.size, q.shape[0]))
        wanted = rows.tolist()
        for t in range(q.shape[0]):
            key = q[t].tobytes()
            memo = self._memo.get(key)
            if memo is None:
                memo = self._memo[key] = {}
                while len(self._memo) > MEMO_STEPS:
                    self._memo.popitem(last=False)
            self._memo.move_to_end(key)
            missing = [r for r in wanted if r not in memo]
            if missing:
                d = np.asarray(self.distance_fn(self.db[missing], q[t:t + 1]), np.float64)
                memo.update(zip(missing, d[:, 0].tolist(), strict=True))
            out[:, t] = [memo[r] for r in wanted]
        return out

    def _trajectory_values(self, enhanced: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Mean enhanced difference of each trajectory, best over allowed trailing lengths."""
        p = self.params
        t_len = enhanced.shape[-1]
        vals = np.where(valid, enhanced, 0.0)[..., ::-1]  # newest first
        ok = np.cumprod(valid[..., ::-1], axis=-1).astype(bool)  # trailing steps all valid
        lengths = np.arange(1, t_len + 1)
        w = p.end_weight
        means = (np.cumsum(vals, axis=-1) + w * vals[..., :1]) / (lengths + w)
        shortest = min(p.min_length or p.ds, t_len)
        means = np.where(ok & (lengths >= shortest), means, np.inf)
        return means.min(axis=-1)

    def _decision(self, cand: np.ndarray, cand_value: np.ndarray, b: int, raw: np.ndarray,
                  valid: np.ndarray) -> float:
        p = self.params
        if p.decision == "enhanced":
            return -float(cand_value[b])
        if p.decision == "raw":
            return -float(raw[valid].mean())
        uw = p.ds if p.uniqueness_window is None else p.uniqueness_window
        outside = np.abs(cand - cand[b]) > uw
        rest = cand_value[outside & np.isfinite(cand_value)]
        return float(rest.min() - cand_value[b]) if rest.size else float("inf")
