"""The point store of a continuation run: every accepted orbit on disk as it is found, so that a
killed ``pendulab continuation`` resumed with ``--resume`` recomputes none of them.

Layout of a store folder: ``continuation.json`` (the manifest: a hash of the request, i.e. the
scenario's content, backend, key, range, period and settings), ``seed.npz`` (the seed orbit)
and ``points/H_NNNNN.npz``, one file per accepted orbit of half H (0: from the seed down, 1:
up), each written through :func:`pendulab.output.atomic_path` (a temporary file moved into
place), so a kill leaves the whole point or nothing. A point holds the orbit, its map value
(image, monodromy, dP/dp), the tangent, the next step and the bifurcations located just before
it; ``.npz`` round-trips floats bit for bit, so a resumed branch equals an uninterrupted one.

The sweep store's rules (:mod:`pendulab.analysis.sweep.store`): a store that holds points is
continued only with ``resume=True`` and only for the same request; otherwise a
:class:`pendulab.analysis.sweep.SweepError` (a UserError) says what to do.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from pendulab.output import atomic_path

from ..sweep.errors import SweepError
from .arclength import Accepted
from .bifurcations import Bifurcation
from .period_map import MapValue
from .shooting import NewtonResult, NewtonStatus

__all__ = ["BranchStore", "request_hash"]

MANIFEST = "continuation.json"
FORMAT = 1
_POINT = re.compile(r"^([01])_(\d{5})\.npz$")


def request_hash(request: dict[str, Any]) -> str:
    """sha256 of the canonical JSON of ``request``."""
    return hashlib.sha256(json.dumps(request, sort_keys=True, default=str).encode()).hexdigest()


def _bifurcation_json(b: Bifurcation) -> dict:
    return {"kind": b.kind, "p": b.p, "y": b.y.tolist(),
            "mu": [[m.real, m.imag] for m in b.multipliers], "located": b.located,
            "index": b.index, "period": b.period,
            "eigenvector": None if b.eigenvector is None else b.eigenvector.tolist()}


def _bifurcation(d: dict) -> Bifurcation:
    return Bifurcation(d["kind"], float(d["p"]), np.array(d["y"], float),
                       np.array([complex(*m) for m in d["mu"]]), bool(d["located"]),
                       int(d["index"]), int(d["period"]),
                       None if d["eigenvector"] is None else np.array(d["eigenvector"], float))


def _write_npz(path: Path, **arrays) -> None:
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def _result_arrays(r: NewtonResult) -> dict[str, np.ndarray]:
    v = r.value
    return {"y": r.y, "p": np.float64(r.p), "image": v.state, "monodromy": v.monodromy,
            "dp": v.parameter_derivative, "residual": np.float64(r.residual),
            "iterations": np.int64(r.iterations)}


def _result(z) -> NewtonResult:
    value = MapValue(z["image"], z["monodromy"], z["dp"])
    return NewtonResult(NewtonStatus.CONVERGED, z["y"], float(z["p"]), value,
                        float(z["residual"]), int(z["iterations"]))


class BranchStore:
    """The store folder ``root`` of one continuation request (see the module docstring)."""

    def __init__(self, root: str | Path, request: dict[str, Any], *, resume: bool):
        self.root = Path(root)
        self.points_dir = self.root / "points"
        self.hash = request_hash(request)
        self.resumed = 0  # points read back instead of computed
        self.written = 0  # points computed and stored by this run
        stored = self._point_files()
        manifest = self.root / MANIFEST
        if stored or (self.root / "seed.npz").exists():
            if not resume:
                raise SweepError(f"{self.root} already holds a continuation ({len(stored)} "
                                 "points stored): rerun with --resume to continue it, or "
                                 f"delete {self.root} to start over")
            old = json.loads(manifest.read_text()) if manifest.exists() else {}
            if old.get("hash") != self.hash:
                raise SweepError(f"cannot --resume {self.root}: it holds another "
                                 "continuation (scenario, backend, key, range, period or "
                                 f"settings differ); delete {self.root} to start over")
        self.points_dir.mkdir(parents=True, exist_ok=True)
        for tmp in self.root.rglob(".*.npz"):  # left by a kill while writing
            tmp.unlink(missing_ok=True)
        if not manifest.exists():
            text = json.dumps({"format": FORMAT, "hash": self.hash, "request": request},
                              indent=2, default=str)
            with atomic_path(manifest) as tmp:
                tmp.write_text(text + "\n")

    def _point_files(self) -> list[Path]:
        if not self.points_dir.is_dir():
            return []
        return sorted(p for p in self.points_dir.iterdir() if _POINT.match(p.name))

    # ---------------------------------------------------------------- the seed orbit
    def seed(self) -> NewtonResult | None:
        path = self.root / "seed.npz"
        if not path.exists():
            return None
        with np.load(path) as z:
            return _result(z)

    def write_seed(self, result: NewtonResult) -> None:
        _write_npz(self.root / "seed.npz", **_result_arrays(result))

    # ---------------------------------------------------------------- accepted orbits
    def history(self, half: int) -> list[Accepted]:
        """The accepted orbits of ``half`` in order (a prefix: points finish in order)."""
        out: list[Accepted] = []
        for path in self._point_files():
            h, k = _POINT.match(path.name).groups()
            if int(h) != half:
                continue
            if int(k) != len(out):
                break
            with np.load(path) as z:
                bifs = tuple(_bifurcation(d) for d in json.loads(str(z["bifurcations"])))
                status = str(z["status"]) or None
                out.append(Accepted(_result(z), z["tangent"], float(z["ds"]), bifs, status))
        self.resumed += len(out)
        return out

    def writer(self, half: int, start: int):
        """``on_accept`` for :func:`.arclength.continue_branch` that stores half ``half``'s
        orbits from index ``start`` on."""
        count = [start]

        def write(a: Accepted) -> None:
            path = self.points_dir / f"{half}_{count[0]:05d}.npz"
            _write_npz(path, **_result_arrays(a.result), tangent=a.tangent,
                       ds=np.float64(a.ds), status=np.str_(a.status or ""),
                       bifurcations=np.str_(json.dumps([_bifurcation_json(b)
                                                        for b in a.bifurcations])))
            count[0] += 1
            self.written += 1

        return write
