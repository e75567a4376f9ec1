"""A torch-free (numpy) convex surrogate of a trained predictor, and the exact LP epigraph the planner embeds.

The planner must not import torch, so the trained network's weights are copied into numpy arrays
(`ConvexSurrogate`, saved as a small `.npz`). `evaluate(features, q)` reproduces the torch forward
pass. For fixed features every layer is z_k = relu(A_k z_{k-1} + B_k q + c_k) with A_k >= 0 (the
nonnegative convex-path weights times the nonnegative gates), so

    min  sum_p value_p z_L[p]   s.t.  z_k >= A_k z_{k-1} + B_k q + c_k,  z_k >= 0

is exact: at the optimum each z equals the network's value (value >= 0 and A_k >= 0 make every z
as small as it can be). `epigraph(features, q_cells, value)` gives that LP's data, restricted to the
cells within the network's receptive field of the quenchable cells; every other cell is a constant.

The convolutions are written out here (shifted sums over the 3x3 window) because numpy has none for
multi-channel images; the epigraph's own forward pass uses scipy's sparse matrices.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError

DENSE_CHANGES = 50_000  # `Epigraph.changes` in dense arrays up to this many unit-cell entries


def conv(w: np.ndarray, x: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Cross-correlation as torch.nn.Conv2d with padding (k - 1) / 2: w [o, i, k, k], x [i, H, W]."""
    o, i, kh, kw = w.shape
    h, wd = x.shape[-2:]
    ph, pw = kh // 2, kw // 2
    xp = np.zeros((i, h + 2 * ph, wd + 2 * pw), dtype=np.float64)
    xp[:, ph : ph + h, pw : pw + wd] = x
    out = np.zeros((o, h, wd), dtype=np.float64)
    for dy in range(kh):
        for dx in range(kw):
            out += np.einsum("oi,ihw->ohw", w[:, :, dy, dx], xp[:, dy : dy + h, dx : dx + wd])
    if b is not None:
        out += b[:, None, None]
    return out


@dataclass(frozen=True)
class Epigraph:
    """LP data of the predictor for one map: variables q (quench fractions of `q_cells`) and z.

    z_i >= sum_j A[i, j] z_j + sum_m B[i, m] q_m + c_i and z_i >= 0, i over n_z variables, with A and B
    in coordinate form (rows, cols, vals). The burn cost is C = const + sum_i obj[i] z_i.
    z_layer, z_channel, z_cell tell which network unit each variable is; A only links a layer to the
    one before it, so the rows are in topological order.
    """

    q_cells: np.ndarray
    z_layer: np.ndarray
    z_channel: np.ndarray
    z_cell: np.ndarray
    a_rows: np.ndarray
    a_cols: np.ndarray
    a_vals: np.ndarray
    b_rows: np.ndarray
    b_cols: np.ndarray
    b_vals: np.ndarray
    c: np.ndarray
    obj: np.ndarray
    const: float

    @property
    def n_z(self) -> int:
        return int(self.c.shape[0])

    def value(self, q: np.ndarray) -> float | np.ndarray:
        """The burn cost for quench fractions q [len(q_cells)], or one per column of q [len(q_cells),
        batch] (at the LP's optimum z, `forward`)."""
        out = self.const + self.obj @ self.forward(q)
        return float(out) if np.ndim(out) == 0 else out

    def forward(self, q: np.ndarray) -> np.ndarray:
        """z [n_z] (or [n_z, batch]) at the LP's optimum for quench fractions q, by propagating
        z = max(0, rhs) layer by layer (the network's forward pass)."""
        q = np.asarray(q, dtype=np.float64)
        z = np.zeros((self.n_z,) + q.shape[1:])
        for rows, prev, b, a, c in self._layers:
            rhs = b @ q + (c[:, None] if q.ndim == 2 else c)
            if prev.size:
                rhs += a @ z[prev]
            z[rows] = np.maximum(0.0, rhs)
        return z

    def changes(self, q: np.ndarray, cells: np.ndarray, values: np.ndarray) -> tuple[float, np.ndarray]:
        """C(q) and, for each c, C(q with q[cells[c]] set to values[c]) - C(q). One q reaches only the
        units within the network's receptive field of its cell, so the differences are propagated as
        sparse columns (exact: relu is applied to every changed row). On a small slot (up to
        DENSE_CHANGES unit-cell entries) they are dense columns instead: there scipy's bookkeeping
        for a sparse matrix a layer costs more than the products (0.9 ms against 0.2 ms a call on the
        suite's slots; from about 50,000 entries the sparse one is faster; one-off)."""
        from scipy import sparse

        q = np.asarray(q, dtype=np.float64)
        cells = np.asarray(cells, dtype=np.int64)
        n = len(cells)
        delta = np.asarray(values, dtype=np.float64) - q[cells]
        dense = self.n_z * n <= DENSE_CHANGES
        if dense:
            dz = np.zeros((self.n_z, n))
        else:
            dq = sparse.csr_matrix((delta, (cells, np.arange(n))), shape=(q.size, n))
            dz = sparse.csr_matrix((self.n_z, n))
        z = np.zeros(self.n_z)
        for rows, prev, b, a, c in self._layers:
            rhs = b @ q + c
            if prev.size:
                rhs += a @ z[prev]
            z_k = np.maximum(0.0, rhs)
            d = b[:, cells].toarray() * delta if dense else b @ dq
            if prev.size:
                d = d + a @ dz[prev]
            if dense:
                dz[rows] = np.maximum(0.0, rhs[:, None] + d) - z_k[:, None]
            else:
                d = d.tocoo()
                new = np.maximum(0.0, rhs[d.row] + d.data) - z_k[d.row]
                dz = dz + sparse.csr_matrix((new, (rows[d.row], d.col)), shape=(self.n_z, n))
            z[rows] = z_k
        return self.const + float(self.obj @ z), np.asarray(dz.T @ self.obj).reshape(-1)

    def reduced(self, q_lo: np.ndarray | None = None, q_hi: np.ndarray | None = None) -> tuple[Epigraph, np.ndarray]:
        """The same burn cost over the box q_lo <= q <= q_hi (default [0, 1]) with fewer variables,
        and a linear term: for every q in the box, reduced.value(q) + lin @ q == self.value(q).

        Interval bounds, layer by layer (a unit's bounds follow from the box and the bounds of the
        units before it), sort the units: one whose input is <= 0 on the whole box is always 0
        and is dropped; one whose input is >= 0 is its input, an affine function of q and the units
        before it, and is substituted wherever it appears. Only units that may switch on the box stay
        variables. Exact for the LP too: every point of the box has these signs, and at the LP's
        optimum each unit is its forward value. On docs/plan.md's goal row 1,607-1,980 units become
        672-813."""
        from scipy import sparse

        nq = int(self.q_cells.size)
        q_lo = np.zeros(nq) if q_lo is None else np.asarray(q_lo, dtype=np.float64)
        q_hi = np.ones(nq) if q_hi is None else np.asarray(q_hi, dtype=np.float64)
        if self.n_z == 0:
            return self, np.zeros(nq)
        n = self.n_z
        layers = self._layers
        if any(r.size and p.size and r.min() < p.max() for r, p, *_ in layers):
            return self, np.zeros(nq)  # (units not stored layer after layer: nothing to gain by sorting)
        # every unit as an affine expression over [q | z] (z columns only for the units kept) plus e0
        blocks = []
        e0 = np.zeros(n)
        lo, hi = np.zeros(n), np.zeros(n)
        keep = np.zeros(n, dtype=bool)
        pres, p0s = [], []
        for rows, prev, b, a, c in layers:
            bp, bn = b.maximum(0), b.minimum(0)
            low, high = c + bp @ q_lo + bn @ q_hi, c + bp @ q_hi + bn @ q_lo
            pre = sparse.hstack([b, sparse.csr_matrix((rows.size, n))]).tocsr()
            p0 = c.copy()
            if prev.size:  # (A >= 0 in a convex network; written for any sign all the same)
                ap, an = a.maximum(0), a.minimum(0)
                low = low + ap @ lo[prev] + an @ hi[prev]
                high = high + ap @ hi[prev] + an @ lo[prev]
                pre = (pre + a @ sparse.vstack(blocks).tocsr()).tocsr()
                p0 = p0 + a @ e0[prev]
            lo[rows], hi[rows] = np.maximum(0.0, low), np.maximum(0.0, high)
            linear = (low >= 0.0) & (high > 0.0)
            free = (low < 0.0) & (high > 0.0)
            unit = sparse.csr_matrix(
                (np.ones(free.sum()), (np.flatnonzero(free), nq + rows[free])), shape=(rows.size, nq + n)
            )
            blocks.append((sparse.diags(linear.astype(np.float64)) @ pre + unit).tocsr())
            e0[rows] = np.where(linear, p0, 0.0)
            keep[rows] = free
            pres.append(pre[free])
            p0s.append(p0[free])
        expr = sparse.vstack(blocks).tocsr()
        obj = np.asarray(expr.T @ self.obj).reshape(-1)
        kept = np.flatnonzero(keep)
        new = np.full(n, -1)
        new[kept] = np.arange(kept.size)
        pre = sparse.vstack(pres).tocoo()  # the kept units' inputs, over [q | z]
        isq = pre.col < nq
        out = replace(
            self,
            z_layer=self.z_layer[kept],
            z_channel=self.z_channel[kept],
            z_cell=self.z_cell[kept],
            a_rows=pre.row[~isq].astype(np.int64),
            a_cols=new[pre.col[~isq] - nq].astype(np.int64),
            a_vals=pre.data[~isq].astype(np.float64),
            b_rows=pre.row[isq].astype(np.int64),
            b_cols=pre.col[isq].astype(np.int64),
            b_vals=pre.data[isq].astype(np.float64),
            c=np.concatenate(p0s).astype(np.float64),
            obj=obj[nq + kept],
            const=float(self.const + self.obj @ e0),
        )
        return out, obj[:nq]

    @cached_property
    def _layers(self) -> list:
        """Per layer k: (its rows, the rows of all earlier layers, B_k and A_k as scipy sparse matrices,
        c_k). A slot's A and B are about 1 % nonzero."""
        from scipy import sparse

        out = []
        for k in range(int(self.z_layer.max()) + 1 if self.n_z else 0):
            rows = np.flatnonzero(self.z_layer == k)
            pos = np.full(self.n_z, -1)
            pos[rows] = np.arange(rows.size)
            prev = np.flatnonzero(self.z_layer < k)
            ppos = np.full(self.n_z, -1)
            ppos[prev] = np.arange(prev.size)
            sel = pos[self.b_rows] >= 0
            b = sparse.csr_matrix(
                (self.b_vals[sel], (pos[self.b_rows[sel]], self.b_cols[sel])), shape=(rows.size, self.q_cells.size)
            )
            sel = pos[self.a_rows] >= 0
            a = sparse.csr_matrix(
                (self.a_vals[sel], (pos[self.a_rows[sel]], ppos[self.a_cols[sel]])), shape=(rows.size, prev.size)
            )
            out.append((rows, prev, b, a, self.c[rows]))
        return out


@dataclass(frozen=True, eq=False)
class ConvexSurrogate:
    """Numpy copy of a ConvPICNN. Weights as torch names them: u.{k}, wy.{k}, gy.{k}, wu.{k}, wz.{k}, gz.{k}."""

    kind: str
    layers: int
    weights: dict[str, np.ndarray] = field(repr=False)

    @classmethod
    def from_model(cls, model) -> ConvexSurrogate:
        state = {k: v.detach().cpu().numpy().astype(np.float64) for k, v in model.net.state_dict().items()}
        return cls(model.kind, model.net.layers, state)

    def save(self, path: str | Path) -> None:
        with open(path, "wb") as fh:  # a file object: numpy would add ".npz" to a name without it
            np.savez(fh, kind=np.array(self.kind), layers=np.array(self.layers), **self.weights)

    @classmethod
    def load(cls, path: str | Path) -> ConvexSurrogate:
        from pyroswarm.fire.io import NPZ_ERRORS, open_npz

        try:
            with open_npz(path, "pyroswarm surrogate") as d:
                weights = {k: d[k] for k in d.files if k not in ("kind", "layers")}
                return cls(str(d["kind"]), int(d["layers"]), weights)
        except (*NPZ_ERRORS, TypeError) as exc:
            raise InputError(f"{path}: not a pyroswarm surrogate ({type(exc).__name__}: {exc})") from None

    def _w(self, name: str, k: int) -> tuple[np.ndarray, np.ndarray | None]:
        return self.weights[f"{name}.{k}.weight"], self.weights.get(f"{name}.{k}.bias")

    def _conv(self, name: str, k: int, x: np.ndarray) -> np.ndarray:
        w, b = self._w(name, k)
        return conv(w, x, b)

    def fixed_parts(self, x: np.ndarray) -> list[dict[str, np.ndarray]]:
        """For features x [C, H, W]: per layer the y gate b, the z gate a (layers >= 1) and the constant c."""
        us = [np.asarray(x, dtype=np.float64)]
        for k in range(self.layers - 1):
            us.append(np.maximum(self._conv("u", k, us[-1]), 0.0))
        parts = []
        for k in range(self.layers):
            p = {"b": self._conv("gy", k, us[k]), "c": self._conv("wu", k, us[k])}
            if k > 0:
                p["a"] = np.maximum(self._conv("gz", k - 1, us[k]), 0.0)
            parts.append(p)
        return parts

    def forward(self, x: np.ndarray, y: np.ndarray, parts: list | None = None) -> list[np.ndarray]:
        """Every layer's z [channels, H, W] for features x [C, H, W] and convex input y [in_y, H, W]."""
        parts = parts or self.fixed_parts(x)
        zs = []
        for k, p in enumerate(parts):
            s = self._conv("wy", k, y * p["b"]) + p["c"]
            if k > 0:
                s = s + self._conv("wz", k - 1, zs[-1] * p["a"])
            zs.append(np.maximum(s, 0.0))
        return zs

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Predicted probability map [H, W]; y is the quench map [H, W] (or [in_y, H, W])."""
        y = np.asarray(y, dtype=np.float64)
        return self.forward(x, y[None] if y.ndim == 2 else y)[-1][0]

    def window_margin(self) -> int:
        """Cells around the fire that the network's outputs near it depend on: each 3x3 convolution
        reaches one cell further (the fixed parts' `layers` convolutions, the z path's `layers`),
        plus one for the LP's neighbour terms."""
        return 2 * self.layers + 2

    def epigraph_near(
        self, x: np.ndarray, q_cells: np.ndarray, value: np.ndarray | None, footprint: np.ndarray
    ) -> Epigraph:
        """`epigraph` on the window of the grid around `footprint` (bool [H, W]: every cell that burns or
        ever burned), `window_margin` cells wider; the whole grid when that window holds more than a
        quarter of it. Inside the window every coefficient is the whole grid's (the margin covers
        the network's reach); outside it the constant's cells are taken as not burning at the next
        period: the network cannot see the fire from there, and the shipped predictor's output
        there is exactly 0 (a test compares the two on a 500x500 fire). On a 500x500 landscape this
        made the epigraph of a 280-cell fire 3.0 -> 0.1 s (docs/plan.md)."""
        h, w = x.shape[-2:]
        rr, cc = np.nonzero(footprint)
        m = self.window_margin()
        if rr.size == 0:
            return self.epigraph(x, q_cells, value)
        r0, r1 = max(0, int(rr.min()) - m), min(h, int(rr.max()) + m + 1)
        c0, c1 = max(0, int(cc.min()) - m), min(w, int(cc.max()) + m + 1)
        if (r1 - r0) * (c1 - c0) * 4 > h * w:
            return self.epigraph(x, q_cells, value)
        value = np.ones(h * w) if value is None else np.asarray(value, dtype=np.float64).reshape(-1)
        q_cells = np.asarray(q_cells, dtype=np.int64)
        qr, qc = np.divmod(q_cells, w)
        sub = self.epigraph(
            x[..., r0:r1, c0:c1], (qr - r0) * (c1 - c0) + (qc - c0), value.reshape(h, w)[r0:r1, c0:c1].reshape(-1)
        )
        zr, zc = np.divmod(sub.z_cell, c1 - c0)
        return replace(sub, q_cells=q_cells, z_cell=(zr + r0) * w + (zc + c0))

    def epigraph(self, x: np.ndarray, q_cells: np.ndarray, value: np.ndarray | None = None) -> Epigraph:
        """The exact LP epigraph of the burn cost as a function of q at `q_cells` (flat indices of the
        [H, W] map; q is 0 elsewhere). Only a convex input of one channel (Convex-NN-SQ) is supported."""
        x = np.asarray(x, dtype=np.float64)
        h, w = x.shape[-2:]
        if self.weights["wy.0.weight"].shape[1] != 1:
            raise InputError("epigraph: only a one-channel convex input (Convex-NN-SQ) can be embedded")
        value = np.ones(h * w) if value is None else np.asarray(value, dtype=np.float64).reshape(-1)
        q_cells = np.asarray(q_cells, dtype=np.int64)
        parts = self.fixed_parts(x)
        base = self.forward(x, np.zeros((1, h, w)), parts)  # constants outside the receptive field
        mark = np.zeros((h, w), dtype=bool)
        mark.reshape(-1)[q_cells] = True
        q_index = np.full(h * w, -1)
        q_index[q_cells] = np.arange(q_cells.size)
        regions = []
        reach = mark.copy()
        for _ in range(self.layers):
            reach = _dilate(reach)
            regions.append(reach.copy())
        zl, zc, zp = [], [], []
        var_of = []  # per layer: [channels, H*W] -> variable index or -1
        for k in range(self.layers):
            nch = base[k].shape[0]
            cells = np.flatnonzero(regions[k].reshape(-1))
            idx = np.full((nch, h * w), -1)
            start = sum(len(a) for a in zl)
            idx[:, cells] = start + np.arange(nch * cells.size).reshape(nch, cells.size)
            var_of.append(idx)
            zl.append(np.full(nch * cells.size, k))
            zc.append(np.repeat(np.arange(nch), cells.size))
            zp.append(np.tile(cells, nch))
        z_layer, z_channel, z_cell = (np.concatenate(a) if a else np.zeros(0, np.int64) for a in (zl, zc, zp))
        n = z_layer.size
        c = np.zeros(n)
        ar, ac, av, br, bc, bv = ([] for _ in range(6))
        rr, cc_ = np.divmod(z_cell, w)
        for k in range(self.layers):
            rows_k = np.flatnonzero(z_layer == k)
            o = z_channel[rows_k]
            c[rows_k] = parts[k]["c"][o, rr[rows_k], cc_[rows_k]]
            wy = self._w("wy", k)[0]
            wz = self._w("wz", k - 1)[0] if k > 0 else None
            for dy in range(3):
                for dx in range(3):
                    sr, sc = rr[rows_k] + dy - 1, cc_[rows_k] + dx - 1
                    inside = (sr >= 0) & (sr < h) & (sc >= 0) & (sc < w)
                    r_in, o_in, sr, sc = rows_k[inside], o[inside], sr[inside], sc[inside]
                    src = sr * w + sc
                    # q term: only at quenchable cells
                    qi = q_index[src]
                    hasq = qi >= 0
                    coef = wy[o_in[hasq], 0, dy, dx] * parts[k]["b"][0, sr[hasq], sc[hasq]]
                    br.append(r_in[hasq])
                    bc.append(qi[hasq])
                    bv.append(coef)
                    if wz is None:
                        continue
                    a = parts[k]["a"]
                    for i in range(a.shape[0]):
                        coef = wz[o_in, i, dy, dx] * a[i, sr, sc]
                        vi = var_of[k - 1][i, src]
                        isvar = vi >= 0
                        ar.append(r_in[isvar])
                        ac.append(vi[isvar])
                        av.append(coef[isvar])
                        np.add.at(c, r_in[~isvar], coef[~isvar] * base[k - 1][i, sr[~isvar], sc[~isvar]])
        last = z_layer == self.layers - 1
        obj = np.where(last, value[z_cell], 0.0)
        outside = ~regions[-1].reshape(-1)
        const = float((base[-1][0].reshape(-1) * value)[outside].sum())

        def cat(parts_):
            return np.concatenate(parts_) if parts_ else np.zeros(0)

        keep = cat(av) != 0
        return Epigraph(
            q_cells=q_cells,
            z_layer=z_layer,
            z_channel=z_channel,
            z_cell=z_cell,
            a_rows=cat(ar).astype(np.int64)[keep],
            a_cols=cat(ac).astype(np.int64)[keep],
            a_vals=cat(av)[keep],
            b_rows=cat(br).astype(np.int64),
            b_cols=cat(bc).astype(np.int64),
            b_vals=cat(bv),
            c=c,
            obj=obj,
            const=const,
        )


def _dilate(mask: np.ndarray) -> np.ndarray:
    h, w = mask.shape
    p = np.zeros((h + 2, w + 2), dtype=bool)
    p[1:-1, 1:-1] = mask
    out = np.zeros_like(mask)
    for dy in range(3):
        for dx in range(3):
            out |= p[dy : dy + h, dx : dx + w]
    return out
