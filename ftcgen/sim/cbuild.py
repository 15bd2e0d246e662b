"""Compile generated C with cffi and wrap one controller instance for NumPy callers."""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import cffi
import numpy as np
from numpy.typing import ArrayLike

from ftcgen.util.cflags import STRICT_FLAGS
from ftcgen.codegen.cunit import CUnit
from ftcgen.util.writer import write_scratch
from ftcgen.pipeline import Emission
from ftcgen.sim.compiler import compiler_argv


@dataclass(frozen=True)
class CompiledModule:
    """A compiled controller module: ``ffi``, ``lib`` and the unit it came from."""

    unit: CUnit
    ffi: Any
    lib: Any

    @property
    def dtype(self) -> type:
        return np.float32 if self.unit.real == "float" else np.float64

    def new(self) -> "Controller":
        return Controller(self)


def write_sources(files: Mapping[str, str], workdir: Path) -> None:
    """Put emitted files into a build directory (the one writer's scratch form)."""
    write_scratch(workdir, files)


def build_module(prefix: str, cdef: str, preamble: str, files: Mapping[str, str], sources: Sequence[str],
                 workdir: Path, flags: Sequence[str]) -> tuple[str, str]:
    """Compile ``sources`` (names of ``files``, already in ``workdir``) with cffi; returns (module name, .so).

    The name carries a hash of the sources and flags, so two builds never load each
    other's module. ``preamble`` is the C of the wrapper itself (cffi's code, which
    gets ``flags`` but not the strict set).
    """
    digest = hashlib.sha256(("".join(files.values()) + cdef + preamble + " ".join(flags)).encode()).hexdigest()[:12]
    modname = f"{prefix}_{digest}"
    ffi = cffi.FFI()
    ffi.cdef(cdef)
    ffi.set_source(modname, preamble, sources=[str(workdir / s) for s in sources], include_dirs=[str(workdir)],
                   extra_compile_args=list(flags), libraries=["m"])
    with _compiler_output(workdir / "compiler.log"):
        return modname, str(ffi.compile(tmpdir=str(workdir), verbose=False))


@contextlib.contextmanager
def _compiler_output(log: Path) -> Iterator[None]:
    """File descriptor 2 goes to ``log`` while cffi runs the compiler, whose children inherit it: a gcc
    still running when a signal ends the run then cannot write after the interrupted line. A failed
    build's messages are replayed on the real stderr; an interruption's are not."""
    sys.stderr.flush()
    saved = os.dup(2)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.dup2(fd, 2)
    failed = False
    try:
        yield
    except Exception:
        failed = True
        raise
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(fd)
        if failed:
            sys.stderr.write(log.read_text(encoding="utf-8", errors="replace"))


def load_module(modname: str, so_path: str) -> Any:
    """Import a module that ``build_module`` compiled (also in a worker process)."""
    spec = importlib.util.spec_from_file_location(modname, so_path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {so_path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def compile_unit(emission: Emission, workdir: Path, opt: str = "-O2") -> CompiledModule:
    """Build the emitted controller as a Python extension, after a strict-flag compile of it alone.

    ``emission`` must hold the cffi declarations (``Artefact.CFFI``).
    """
    unit = emission.unit
    if emission.cdef is None:
        raise ValueError("compile_unit needs the cffi declarations: emit with Artefact.CFFI")
    files = emission.controller_sources()
    source = emission.c_file
    write_sources(files, workdir)
    strict_check(workdir / source, workdir, opt)
    modname, so_path = build_module(f"_ftcbench_{unit.name}", emission.cdef,
                                    f'#include "{unit.header}"', files, [source], workdir, [opt, "-std=c99"])
    module = load_module(modname, so_path)
    return CompiledModule(unit, module.ffi, module.lib)


def strict_check(source: Path, workdir: Path, opt: str) -> None:
    """Compile the controller alone with the strict warning set; any warning fails."""
    cmd = [*compiler_argv(), *STRICT_FLAGS, opt, "-c", str(source), "-o", str(workdir / "strict_check.o")]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr}")


class Controller:
    """One ``<name>_ctrl`` instance with NumPy-friendly calls."""

    def __init__(self, module: CompiledModule) -> None:
        self.module = module
        self.ffi, self.lib = module.ffi, module.lib
        self.name = module.unit.name
        self.n = module.unit.n
        self.dtype = module.dtype
        self.c = self.ffi.new(f"{self.name}_ctrl *")
        self._x = self.ffi.new(f"{self.name}_real[{self.n}]")
        self._r = self.ffi.new(f"{self.name}_real[{self.n + 1}]")
        self._u = self.ffi.new(f"{self.name}_real *")
        self.measured = module.unit.measured  # index in x of each y[k] (sensors:), else ()
        self._y = self.ffi.new(f"{self.name}_real[{max(1, len(self.measured))}]")
        self._counts = self.ffi.new(f"int32_t[{max(1, len(self.measured))}]")
        self.init_rc = self.init()

    def call(self, fn: str, *args: Any) -> Any:
        return getattr(self.lib, f"{self.name}_{fn}")(*args)

    def init(self) -> int:
        """``_init``: tick 0 and the defaults; OK, or EPARAM when the defaults are refused."""
        return int(self.call("init", self.c))

    def default_params(self) -> dict[str, Any]:
        """``_default_params`` as a dict: K (list), tau, ell, u_min, u_max, u_safe."""
        p = self.ffi.new(f"{self.name}_params *")
        self.call("default_params", p)
        out = {"K": list(p.k), "tau": p.tau, "ell": p.ell, "u_min": p.u_min, "u_max": p.u_max, "u_safe": p.u_safe}
        for field in ("u_rate_limit", "fe_limit", "fe_time"):  # the drive features' members, when the model has them
            if hasattr(p, field):
                out[field] = getattr(p, field)
        if self.module.unit.tuning_field:
            out["tuning"] = list(getattr(p, self.module.unit.tuning_field))
        return out

    def params(self, **changes: Any) -> Any:
        """A ``<name>_params`` filled by ``_default_params``, then ``changes`` (K, tau, ell, u_min, u_max, u_safe,
        and ``tuning``: the estimator's cutoff_hz or lipschitz entries)."""
        p = self.ffi.new(f"{self.name}_params *")
        self.call("default_params", p)
        for key, value in changes.items():
            if key in ("K", "tuning"):
                target = p.k if key == "K" else getattr(p, self.module.unit.tuning_field)
                for i, k in enumerate(np.asarray(value, dtype=np.float64)):
                    target[i] = k
            else:
                setattr(p, key, value)
        return p

    def set_params(self, K: ArrayLike, tau: float, ell: float, u_min: float, u_max: float,
                   u_safe: float | None = None, tuning: ArrayLike | None = None) -> int:
        """``_set_params``; the accepted set takes effect at the next step. ``tuning`` None: the file's settings."""
        extra: dict[str, Any] = {} if u_safe is None else {"u_safe": u_safe}
        if tuning is not None:
            extra["tuning"] = tuning
        return int(self.call("set_params", self.c, self.params(K=K, tau=tau, ell=ell, u_min=u_min, u_max=u_max, **extra)))

    def status(self) -> int:
        """``_status``: the ``<NAME>_S_...`` bits of the last step."""
        return int(self.call("status", self.c))

    def clear_fault(self) -> int:
        """``_clear_fault`` (a model with ``controller.following_error``): the next step re-arms the trip."""
        return int(self.call("clear_fault", self.c))

    def set_tick(self, tick: int) -> None:
        self.call("set_tick", self.c, tick)

    @property
    def tick(self) -> int:
        return int(self.call("tick", self.c))

    def reference(self) -> np.ndarray:
        out = self.ffi.new(f"{self.name}_real[{self.n + 1}]")
        self.call("reference", self.c, out)
        return np.array(list(out), dtype=np.float64)

    def step(self, x: ArrayLike) -> tuple[int, float]:
        for i, v in enumerate(np.asarray(x, dtype=np.float64)):
            self._x[i] = float(v)
        rc = self.call("step", self.c, self._x, self._u)
        return int(rc), float(self._u[0])

    def step_ref(self, x: ArrayLike, r: ArrayLike) -> tuple[int, float]:
        for i, v in enumerate(np.asarray(x, dtype=np.float64)):
            self._x[i] = float(v)
        for i, v in enumerate(np.asarray(r, dtype=np.float64)):
            self._r[i] = float(v)
        rc = self.call("step_ref", self.c, self._x, self._r, self._u)
        return int(rc), float(self._u[0])

    def step_meas(self, y: ArrayLike) -> tuple[int, float]:
        """``_step_meas`` with y[k] the k-th state of ``sensors.measured``."""
        for i, v in enumerate(np.asarray(y, dtype=np.float64)):
            self._y[i] = float(v)
        rc = self.call("step_meas", self.c, self._y, self._u)
        return int(rc), float(self._u[0])

    def step_meas_ref(self, y: ArrayLike, r: ArrayLike) -> tuple[int, float]:
        for i, v in enumerate(np.asarray(y, dtype=np.float64)):
            self._y[i] = float(v)
        for i, v in enumerate(np.asarray(r, dtype=np.float64)):
            self._r[i] = float(v)
        rc = self.call("step_meas_ref", self.c, self._y, self._r, self._u)
        return int(rc), float(self._u[0])

    def step_counts(self, counts: ArrayLike) -> tuple[int, float]:
        """``_step_counts`` (integer encoders) with counts[k] the int32 count of the k-th state of ``sensors.measured``."""
        self._fill_counts(counts)
        rc = self.call("step_counts", self.c, self._counts, self._u)
        return int(rc), float(self._u[0])

    def step_counts_ref(self, counts: ArrayLike, r: ArrayLike) -> tuple[int, float]:
        self._fill_counts(counts)
        for i, v in enumerate(np.asarray(r, dtype=np.float64)):
            self._r[i] = float(v)
        rc = self.call("step_counts_ref", self.c, self._counts, self._r, self._u)
        return int(rc), float(self._u[0])

    def _fill_counts(self, counts: ArrayLike) -> None:
        for i, v in enumerate(np.asarray(counts, dtype=np.int64)):
            self._counts[i] = int(v)  # cffi refuses a value outside int32: the caller wraps (estimators.wrap_int32)

    def estimate(self) -> np.ndarray:
        """``_estimate``: the xhat the last measured step used."""
        out = self.ffi.new(f"{self.name}_real[{self.n}]")
        self.call("estimate", self.c, out)
        return np.array(list(out), dtype=np.float64)

    def disturbance(self) -> float:
        """``_disturbance``: d_hat after the last step (controller.disturbance: integral or observer)."""
        return float(self.call("disturbance", self.c))

    def reset_disturbance(self) -> None:
        self.call("reset_disturbance", self.c)

    def reset_estimator(self) -> None:
        self.call("reset_estimator", self.c)
