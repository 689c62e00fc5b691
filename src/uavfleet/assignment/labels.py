"""Task and UAV ids and cost input as every assigner takes them: ids are ``str`` or
``int``, sorted ints first; costs a mapping uav -> task -> cost or a 2-D matrix.

Shared by the in-process negotiation (:mod:`uavfleet.assignment.negotiation`) and its lossy
form (:mod:`uavfleet.assignment.lossy`), which uses the negotiation itself: a module of its
own so neither imports the other for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from uavfleet.errors import InputError

Label = str | int
CostsInput = Mapping[Label, Mapping[Label, float]] | npt.ArrayLike


def label_key(label: Label) -> tuple[int, int, str]:
    """Sort key for ids: ints (natural order) before strings (lexicographic)."""
    if isinstance(label, bool) or not isinstance(label, int | str):
        raise InputError(f"id {label!r}: must be a str or an int")
    if isinstance(label, int):
        return (0, label, "")
    return (1, 0, label)


def normalise(
    costs: CostsInput, uavs: Sequence[Label] | None, tasks: Sequence[Label] | None
) -> tuple[npt.NDArray[np.float64], list[Label], list[Label]]:
    """Matrix with rows/cols in sorted-id order plus those ids."""
    if isinstance(costs, Mapping):
        u_labels = list(costs)
        t_set: dict[Label, None] = {}
        for u in u_labels:
            row = costs[u]
            if not isinstance(row, Mapping):
                raise InputError(f"costs[{u!r}]: must be a mapping task -> cost")
            for t in row:
                t_set[t] = None
        t_labels = list(t_set)
        mat = np.full((len(u_labels), len(t_labels)), math.inf)
        tpos = {t: k for k, t in enumerate(t_labels)}
        for i, u in enumerate(u_labels):
            for t, c in costs[u].items():
                mat[i, tpos[t]] = float(c)
    else:
        mat = np.array(costs, dtype=np.float64)
        if mat.ndim != 2:
            raise InputError(f"costs: must be a 2-D matrix (uav x task), got shape {mat.shape}")
        u_labels = list(uavs) if uavs is not None else list(range(mat.shape[0]))
        t_labels = list(tasks) if tasks is not None else list(range(mat.shape[1]))
        if len(u_labels) != mat.shape[0]:
            raise InputError(f"uavs: {len(u_labels)} labels for {mat.shape[0]} matrix rows")
        if len(t_labels) != mat.shape[1]:
            raise InputError(f"tasks: {len(t_labels)} labels for {mat.shape[1]} matrix columns")
    for name, labels in (("uavs", u_labels), ("tasks", t_labels)):
        if len(set(labels)) != len(labels):
            raise InputError(f"{name}: duplicate ids")
    if np.isnan(mat).any():
        raise InputError("costs: NaN is not a cost (use inf for infeasible)")
    if (mat == -math.inf).any():
        raise InputError("costs: -inf is not a cost")
    ur = sorted(range(len(u_labels)), key=lambda i: label_key(u_labels[i]))
    tr = sorted(range(len(t_labels)), key=lambda j: label_key(t_labels[j]))
    mat = mat[np.ix_(ur, tr)] if mat.size else mat.reshape(len(ur), len(tr))
    return mat, [u_labels[i] for i in ur], [t_labels[j] for j in tr]
