"""CasADi functions compiled to C once and called through ``ctypes`` with buffers kept between
calls: the per-call cost is a few microseconds, where CasADi's own Python call costs tens.

``compile_function(fn)`` generates ``fn``'s C code (CasADi's code generator), compiles it with
the system C compiler (``$CC``, else ``cc``, ``gcc`` or ``clang``) into the user cache folder
(``codegen/``, keyed by a hash of the C source and the compiler command, so a changed model,
setting or CasADi version builds a new entry), and loads it. An entry that cannot be loaded, or
that records another key, is deleted with one warning line and compiled again. Without a C compiler it returns
None, and says so once on stderr: each caller keeps an interpreted path for that case.

Inputs must be dense (outputs are made dense); arrays are passed and returned as (rows, cols) matrices in
CasADi's column-major order (a vector is (n,)). Returned arrays are views of buffers that the
next call overwrites: copy what is kept.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from cablesim.cache import cache_dir, discard
from cablesim.errors import SolverError
from cablesim.lazy import lazy_module

ca = lazy_module("casadi")

FLAGS = ("-O2", "-fPIC", "-shared")
KEY_SYMBOL = "cablesim_cache_key"
_warned = False
_loaded: dict[Path, ctypes.CDLL] = {}


def find_compiler() -> str | None:
    """The C compiler to use, or None."""
    explicit = os.environ.get("CC")
    if explicit:
        return shutil.which(explicit)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _shape(sparsity) -> tuple[int, int]:
    if not sparsity.is_dense():
        raise SolverError("compile_function needs dense inputs and outputs")
    return sparsity.size1(), sparsity.size2()


class CompiledFunction:
    """A compiled CasADi function: ``f(*inputs) -> tuple of outputs``."""

    def __init__(self, fn, lib: ctypes.CDLL):
        self.name = fn.name()
        self._fn = getattr(lib, self.name)
        self._fn.restype = ctypes.c_int
        self.in_shapes = [_shape(fn.sparsity_in(i)) for i in range(fn.n_in())]
        self.out_shapes = [_shape(fn.sparsity_out(i)) for i in range(fn.n_out())]
        self._in = [np.zeros(r * c) for r, c in self.in_shapes]
        self._out = [np.zeros(r * c) for r, c in self.out_shapes]
        double_p = ctypes.POINTER(ctypes.c_double)
        self._arg = (double_p * max(fn.sz_arg(), 1))(*[b.ctypes.data_as(double_p) for b in self._in])
        self._res = (double_p * max(fn.sz_res(), 1))(*[b.ctypes.data_as(double_p) for b in self._out])
        self._iw = (ctypes.c_longlong * max(fn.sz_iw(), 1))()
        self._w = (ctypes.c_double * max(fn.sz_w(), 1))()
        self._views = [
            b if c == 1 else b.reshape(c, r).T for b, (r, c) in zip(self._out, self.out_shapes, strict=True)
        ]
        self._in_views = [
            b if c == 1 else b.reshape(c, r).T for b, (r, c) in zip(self._in, self.in_shapes, strict=True)
        ]

    def __call__(self, *inputs):
        for view, value in zip(self._in_views, inputs, strict=True):
            view[...] = value
        self._run()
        return tuple(self._views)

    def call_flat(self, *inputs):
        """The same with each input given, and each output returned, as its column-major
        values in one flat array (no reshaping)."""
        for buffer, value in zip(self._in, inputs, strict=True):
            buffer[:] = value
        self._run()
        return self._out

    def _run(self) -> None:
        if self._fn(self._arg, self._res, self._iw, self._w, 0) != 0:
            raise SolverError(f"compiled function {self.name} failed")


def library_path(source: str, compiler: str, flags: tuple[str, ...] = FLAGS) -> Path:
    digest = hashlib.sha256((source + "\0" + compiler + "\0" + " ".join(flags)).encode()).hexdigest()
    return cache_dir() / "codegen" / f"{digest[:24]}.so"


def _compiler_or_warn() -> str | None:
    global _warned
    compiler = find_compiler()
    if compiler is None and not _warned:
        print(
            "cablesim: no C compiler found (set CC or install gcc): "
            "generated code is off, the slower interpreted paths are used",
            file=sys.stderr,
        )
        _warned = True
    return compiler


def _compile(
    source_file: Path, library: Path, compiler: str, name: str, flags: tuple[str, ...] = FLAGS
) -> None:
    """Compile the generated C file into ``library``, which records its own key (its file name)
    as the symbol ``KEY_SYMBOL``, so a loaded library can be checked against its entry."""
    library.parent.mkdir(parents=True, exist_ok=True)
    with open(source_file, "a") as handle:
        handle.write(f'\nconst char {KEY_SYMBOL}[] = "{library.stem}";\n')
    out = library.parent / f".tmp-{os.getpid()}-{library.name}"
    cmd = [compiler, *flags, str(source_file), "-o", str(out), "-lm"]
    # its own session: a Ctrl+C on the terminal is the run's to handle, not a half-written library
    done = subprocess.run(cmd, capture_output=True, text=True, start_new_session=True)
    if done.returncode != 0:
        message = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise SolverError(f"compiling {name} with {compiler} failed: {message}")
    os.replace(out, library)


def _open(library: Path) -> ctypes.CDLL | None:
    """The loaded library, or None when the entry cannot be loaded or holds another key (it is
    then deleted with one warning line)."""
    if library in _loaded:
        return _loaded[library]
    try:
        lib = ctypes.CDLL(str(library))
        stored = (ctypes.c_char * (len(library.stem) + 1)).in_dll(lib, KEY_SYMBOL).value.decode()
    except (OSError, ValueError) as exc:
        discard(library, str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
        return None
    if stored != library.stem:
        discard(library, f"built under key {stored!r}")
        return None
    _loaded[library] = lib
    return lib


def _library(
    source_file: Path, compiler: str, name: str, flags: tuple[str, ...] = FLAGS, announce: str = ""
) -> tuple[ctypes.CDLL, Path]:
    """The cached shared library of a generated C file and its path, compiled on a miss (with
    ``announce`` said on stderr first, when given), and compiled again once when the cached
    one cannot be loaded."""
    library = library_path(source_file.read_text(), compiler, flags)
    if library.exists():
        lib = _open(library)
        if lib is not None:
            return lib, library
    if announce:
        print(f"cablesim: {announce}", file=sys.stderr, flush=True)
    _compile(source_file, library, compiler, name, flags)
    lib = _open(library)
    if lib is None:
        raise SolverError(f"the compiled {name} ({library}) cannot be loaded")
    return lib, library


def compile_function(fn) -> CompiledFunction | None:
    """``fn`` compiled to C and loaded (cached); None when no C compiler is found (the caller
    then takes its own slower path)."""
    compiler = _compiler_or_warn()
    if compiler is None:
        return None
    if not all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out())):
        inputs = fn.mx_in()
        fn = ca.Function(fn.name(), inputs, [ca.densify(o) for o in fn.call(inputs)])
    with tempfile.TemporaryDirectory(prefix="cablesim-cg-") as tmp:
        gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False, "casadi_int": "long long int"})
        gen.add(fn)
        lib, _ = _library(Path(gen.generate(tmp + os.sep)), compiler, fn.name())
    return CompiledFunction(fn, lib)


NLP_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_grad", "nlp_jac_g", "nlp_hess_l")  # what IPOPT calls
NLP_FLAGS = ("-O1", "-fPIC", "-shared")  # an NLP's exact Hessian is megabytes of C: -O2 doubles the build


def compile_nlp(solver, what: str) -> Path | None:
    """The functions an NLP solver evaluates (its objective, constraints and their derivatives)
    compiled to one shared library (cached), for ``casadi.nlpsol(name, plugin, str(path),
    options)``; None without a C compiler. ``what`` names it in the one line said before a
    build."""
    compiler = _compiler_or_warn()
    if compiler is None:
        return None
    name = solver.name()
    with tempfile.TemporaryDirectory(prefix="cablesim-cg-") as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_int": "long long int"})
        gen.add(solver.oracle())  # "nlp": what the loader looks for, beside its derivatives
        for function in NLP_FUNCTIONS:
            gen.add(solver.get_function(function))
        announce = f"compiling {what}, once (cached)"
        _, path = _library(Path(gen.generate(tmp + os.sep)), compiler, name, NLP_FLAGS, announce)
    return path
