"""A swing path searched through the leg's workspace, around the rungs.

:func:`asterisk_logs.gait.swing.swing_waypoints` passes the rungs on straight vertical lines a
clearance in front of or behind the rung plane. Where the leg cannot reach such a line (near
its J1 a leg cannot fold: leg 0 between 160 and 265 mm above its rung reaches no x below
about 64 mm, at l = 300 mm with the body pitched towards the ladder), :func:`search_path`
finds a path on a grid instead: through the points the leg reaches, at least a clearance from
every rung's axis. Between the rungs nothing is in the leg plane, so that path may come as
close to the rung plane as the clearance around the rungs allows.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Sequence

__all__ = ["clear_of", "search_path"]

Point = tuple[float, float]
_NEIGHBOURS = tuple(
    (di, dj, math.hypot(di, dj))
    for di, dj in itertools.product((-1, 0, 1), repeat=2)
    if (di, dj) != (0, 0)
)


def _segment_free(a: Point, b: Point, free: Callable[[Point], bool], step: float) -> bool:
    n = max(1, math.ceil(math.dist(a, b) / step))
    return all(
        free((a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n)) for k in range(1, n + 1)
    )


def clear_of(
    start: Point, goal: Point, rungs: Sequence[Point], clearance: float
) -> Callable[[Point], bool]:
    """Whether a point of a path from ``start`` to ``goal`` is ``clearance`` [m] from the axis
    of every rung in ``rungs``. The ends may lie nearer a rung (a hook leaves and meets its
    rung there): within ``clearance`` of an end, a point is clear when it is no nearer a rung
    than the nearer end is."""

    def near(p: Point) -> float:
        return min((math.dist(p, r) for r in rungs), default=math.inf)

    floor = min(clearance, near(start), near(goal)) - 1e-9

    def clear(p: Point) -> bool:
        d = near(p)
        if d >= clearance - 1e-9:
            return True
        return d >= floor and min(math.dist(p, start), math.dist(p, goal)) <= clearance

    return clear


def search_path(
    start: Point,
    goal: Point,
    reachable: Callable[[Point], bool],
    rungs: Sequence[Point],
    clearance: float,
    *,
    cell: float = 0.005,
    margin: float = 0.08,
) -> list[Point] | None:
    """Corner points [start, ..., goal] of a path the leg reaches, ``clearance`` [m] from the
    axis of every rung in ``rungs`` (x, z in the leg plane), or None if there is none.

    Shortest path on a grid of ``cell`` [m] anchored at ``start`` (8 neighbours), inside the
    box around start, goal and rungs widened by ``margin`` [m]; then shortened to a few
    straight segments that stay free (checked every ``cell`` / 2). Near its ends a path may
    come nearer a rung, as its ends are (:func:`clear_of`).
    """
    xs = [start[0], goal[0], *(r[0] for r in rungs)]
    zs = [start[1], goal[1], *(r[1] for r in rungs)]
    lo_x, hi_x = min(xs) - margin, max(xs) + margin
    lo_z, hi_z = min(zs) - margin, max(zs) + margin

    around = clear_of(start, goal, rungs, clearance)

    def free(p: Point) -> bool:
        inside = lo_x <= p[0] <= hi_x and lo_z <= p[1] <= hi_z
        return inside and around(p) and reachable(p)

    cells = _grid_search(start, goal, free, cell)
    if cells is None:
        return None
    pts = [(start[0] + i * cell, start[1] + j * cell) for i, j in cells[1:]]
    return _shorten([start, *pts, goal], free, 0.5 * cell)


def _grid_search(
    start: Point, goal: Point, free: Callable[[Point], bool], cell: float
) -> list[tuple[int, int]] | None:
    """A* on the grid anchored at ``start``: the cells from start to one from which the goal
    is a free straight line away, or None. A step is free where its end and its midpoint are
    (a rung's disc cuts a 5 mm step's chord by at most 0.03 mm between them)."""

    def at(c: tuple[int, int]) -> Point:
        return (start[0] + c[0] * cell, start[1] + c[1] * cell)

    def half_free(h: tuple[int, int]) -> bool:  # on the grid of half cells: an edge's midpoint
        if h not in memo:
            memo[h] = free((start[0] + h[0] * 0.5 * cell, start[1] + h[1] * 0.5 * cell))
        return memo[h]

    memo: dict[tuple[int, int], bool] = {}
    came: dict[tuple[int, int], tuple[int, int] | None] = {(0, 0): None}
    cost = {(0, 0): 0.0}
    queue: list[tuple[float, int, tuple[int, int]]] = [(math.dist(start, goal) / cell, 0, (0, 0))]
    counter = itertools.count(1)
    end: tuple[int, int] | None = None
    while queue:
        _, _, c = heapq.heappop(queue)
        p = at(c)
        if math.dist(p, goal) <= 1.5 * cell and _segment_free(p, goal, free, 0.5 * cell):
            end = c
            break
        for di, dj, d in _NEIGHBOURS:
            n = (c[0] + di, c[1] + dj)
            g = cost[c] + d
            if g >= cost.get(n, math.inf):
                continue
            if not (half_free((2 * n[0], 2 * n[1])) and half_free((c[0] + n[0], c[1] + n[1]))):
                continue
            cost[n] = g
            came[n] = c
            heapq.heappush(queue, (g + math.dist(at(n), goal) / cell, next(counter), n))
    if end is None:
        return None
    cells: list[tuple[int, int]] = []
    k: tuple[int, int] | None = end
    while k is not None:
        cells.append(k)
        k = came[k]
    return cells[::-1]


def _shorten(pts: list[Point], free: Callable[[Point], bool], step: float) -> list[Point]:
    """Corners of ``pts``, each the farthest point the last one sees on a free straight line."""
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = i + 1
        while j + 1 < len(pts) and _segment_free(pts[i], pts[j + 1], free, step):
            j += 1
        out.append(pts[j])
        i = j
    return out
