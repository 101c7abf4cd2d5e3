"""Convex pieces in bulk: uniform arrays of pieces and chains of piece sequences.

A 1024 x 1024 terrain has two million exact prisms; one :class:`ConvexPiece` object each would
cost tens of seconds and gigabytes. :class:`PieceArray` keeps them as two arrays and makes a
``ConvexPiece`` only when one is indexed; :class:`PieceChain` concatenates piece sequences
without copying; :func:`stack_pieces` turns any of them into padded plane arrays and bounds,
vectorised for arrays.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterator, Sequence
from typing import overload

import numpy as np

from planner.core.geometry import ConvexPiece

PAD_D = 1e300  # a padding plane 0·x <= PAD_D is always satisfied


class PieceArray(Sequence[ConvexPiece]):
    """``m`` convex pieces with the same numbers of vertices and planes, as arrays.

    Args:
        vertices: (m, nv, 3) float64 vertices of each piece.
        planes: (m, k, 4) float64 unit outward planes of each piece (as ``ConvexPiece``).
        solid: index of the solid every piece belongs to.
    """

    __slots__ = ("planes", "solid", "vertices")

    def __init__(self, vertices: np.ndarray, planes: np.ndarray, solid: int = 0) -> None:
        self.vertices = vertices
        self.planes = planes
        self.solid = int(solid)

    def __len__(self) -> int:
        return int(self.planes.shape[0])

    @overload
    def __getitem__(self, i: int) -> ConvexPiece: ...
    @overload
    def __getitem__(self, i: slice) -> PieceArray: ...
    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return PieceArray(self.vertices[i], self.planes[i], self.solid)
        return ConvexPiece(vertices=self.vertices[i], planes=self.planes[i], solid=self.solid)

    def with_solid(self, solid: int) -> PieceArray:
        """The same pieces, tagged with another solid index (arrays shared)."""
        return PieceArray(self.vertices, self.planes, solid)


class PieceChain(Sequence[ConvexPiece]):
    """The concatenation of piece sequences (tuples, :class:`PieceArray`), without copying."""

    __slots__ = ("_offsets", "parts")

    def __init__(self, parts: Sequence[Sequence[ConvexPiece]]) -> None:
        self.parts = tuple(p for p in parts if len(p))
        self._offsets = [0]
        for p in self.parts:
            self._offsets.append(self._offsets[-1] + len(p))

    def __len__(self) -> int:
        return self._offsets[-1]

    def __iter__(self) -> Iterator[ConvexPiece]:
        for p in self.parts:
            yield from p

    @overload
    def __getitem__(self, i: int) -> ConvexPiece: ...
    @overload
    def __getitem__(self, i: slice) -> tuple[ConvexPiece, ...]: ...
    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return tuple(self[k] for k in range(*i.indices(len(self))))
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(i)
        k = bisect.bisect_right(self._offsets, i) - 1
        return self.parts[k][i - self._offsets[k]]


def _flat(pieces: Sequence[ConvexPiece]) -> list[Sequence[ConvexPiece]]:
    if isinstance(pieces, PieceChain):
        return [q for p in pieces.parts for q in _flat(p)]
    return [pieces]


def stack_pieces(
    pieces: Sequence[ConvexPiece],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(planes, lo, hi, solid) of every piece, in order.

    Returns:
        planes (n, k, 4) float64 padded with rows (0, 0, 0, PAD_D); lo, hi (n, 3) float64
        bounds of each piece's vertices; solid (n,) int64.
    """
    blocks = []
    for part in _flat(pieces):
        if not len(part):
            continue
        if isinstance(part, PieceArray):
            v = part.vertices
            blocks.append(
                (part.planes, v.min(axis=1), v.max(axis=1), np.full(len(part), part.solid))
            )
            continue
        k = max(len(p.planes) for p in part)
        planes = np.zeros((len(part), k, 4))
        planes[:, :, 3] = PAD_D
        for i, p in enumerate(part):
            planes[i, : len(p.planes)] = p.planes
        lo = np.array([p.vertices.min(0) for p in part]).reshape(-1, 3)
        hi = np.array([p.vertices.max(0) for p in part]).reshape(-1, 3)
        blocks.append((planes, lo, hi, np.array([p.solid for p in part], dtype=np.int64)))
    if not blocks:
        return np.zeros((0, 1, 4)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64)
    k = max(b[0].shape[1] for b in blocks)
    padded = []
    for b in blocks:
        if b[0].shape[1] < k:
            extra = np.zeros((len(b[0]), k - b[0].shape[1], 4))
            extra[:, :, 3] = PAD_D
            padded.append(np.concatenate([b[0], extra], axis=1))
        else:
            padded.append(np.asarray(b[0], dtype=np.float64))
    planes = padded[0] if len(padded) == 1 else np.concatenate(padded)
    cat = [np.concatenate([b[i] for b in blocks]) for i in (1, 2, 3)]
    return planes, cat[0], cat[1], cat[2].astype(np.int64)
