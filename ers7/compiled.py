"""Whether the compiled kernels run, and the numba settings they share.

The kernels: the simulator's :mod:`fieldsim.body_kernel`, :mod:`fieldsim.servo_kernel` and
:mod:`fieldsim.raster_kernel`, the runtime's :mod:`runtime.odometry_kernel`, and the kinematics
both share, :mod:`ers7.kinematics_kernel`.  It sits in ``ers7``, below both, so one switch turns
every kernel off.  Each is bit for bit the interpreted code it stands for (the tests compare
them); ``ERS7_COMPILED=0`` in the environment runs the interpreted code instead, without
importing numba: for a machine where numba cannot be installed, or an emulated one where
importing it and loading its cache takes minutes (the vcan suite's VM).  Read once, at import.
Importing this module imports no numba; :func:`jit` does.
"""

from __future__ import annotations

import os

#: The compiled kernels are used (the default); ``ERS7_COMPILED=0`` turns them off.
ENABLED = os.environ.get("ERS7_COMPILED", "1").strip() not in ("0", "no", "false", "off")


def jit(fn=None, *, ieee_division: bool = False):
    """numba's settings for every kernel: no fastmath (IEEE order kept, no fused multiply-adds),
    Intel SVML off (its vector maths differ from the C library's in the last bit), cached beside
    the module or in the user's cache; where no cache directory is writable at all (a read-only
    system), compiled in each process instead of failing to import.  ``ieee_division``: a float
    divided by zero gives an infinity or a NaN, as in numpy, instead of raising (numba's default,
    Python's rule).  Used bare (``@jit``) or with options (``@jit(ieee_division=True)``).
    Raises ``ImportError`` if numba was imported elsewhere first with SVML on."""
    if fn is None:
        return lambda f: jit(f, ieee_division=ieee_division)
    if not ENABLED:  # ERS7_COMPILED=0: the same function, run as Python (numba is never imported)
        return fn
    os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")  # read by numba when first imported
    import numba  # noqa: PLC0415 -- only a kernel module imports numba

    if numba.config.USING_SVML:  # pragma: no cover -- only if numba was imported before with SVML on
        raise ImportError("the ers7 kernels need numba without Intel SVML "
                          "(set NUMBA_DISABLE_INTEL_SVML=1 before importing numba)")
    options = {"nogil": True, "error_model": "numpy" if ieee_division else "python"}
    try:
        return numba.njit(cache=True, **options)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(**options)(fn)


#: every module compiled with :func:`jit`, from the checkout's root (a test checks the list is whole)
KERNEL_MODULES = (
    "ers7/contract/codec_kernel.py", "ers7/kinematics_kernel.py",
    "fieldsim/body_kernel.py", "fieldsim/camera_pose_kernel.py", "fieldsim/camera_response.py",
    "fieldsim/raster_kernel.py", "fieldsim/servo_kernel.py",
    "runtime/ball_filter_kernel.py", "runtime/motion/gait_kernel.py", "runtime/odometry_kernel.py",
    "runtime/particles_kernel.py",
    "vision/colour_kernel.py", "vision/pose_kernel.py", "vision/segment_kernel.py",
)
#: a cold cache's cost, measured on a 2-core Zen 5 (benchmarks/RESULTS.md, "A cold kernel cache")
COLD_COMPILE_NOTE = "about 40 s on a 2-core Zen 5"


def uncached_kernels(root=None, cache_dirs=None, modules=KERNEL_MODULES) -> list[str]:
    """The kernel ``modules`` (:data:`KERNEL_MODULES`, under ``root``: the checkout) that numba has no
    cache for yet, so that their first use compiles them: none has an index file (``.nbi``) where
    numba looks -- in ``NUMBA_CACHE_DIR`` when it is set (numba then uses it alone), else beside the
    module in ``__pycache__`` or in numba's user-wide cache (``cache_dirs`` replaces both; in each
    the module's folder is numba's sub-folder name for it).  Empty when the kernels are off."""
    from pathlib import Path  # noqa: PLC0415

    if not ENABLED:
        return []
    root = Path(__file__).resolve().parent.parent if root is None else Path(root)
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    cold = []
    for rel in modules:
        mod = root / rel
        mirror = _cache_subpath(mod)
        if cache_dirs is not None:
            places = [Path(d) / mirror for d in cache_dirs] + [mod.parent / "__pycache__"]
        elif user_dir:
            places = [Path(user_dir) / mirror]
        else:
            places = [mod.parent / "__pycache__", Path.home() / ".cache" / "numba" / mirror]
        if not any(p.is_dir() and any(p.glob(f"{mod.stem}.*.nbi")) for p in places):
            cold.append(rel)
    return cold


def _cache_subpath(module_file) -> str:
    """numba's folder for a module's cache inside a cache directory (``_CacheLocator.
    get_suitable_cache_subpath``: the folder's name and the SHA-1 of its absolute path)."""
    import hashlib  # noqa: PLC0415

    folder = os.path.dirname(os.path.abspath(module_file))
    return "_".join([os.path.split(folder)[-1], hashlib.sha1(folder.encode()).hexdigest()])


_COLD_NOTED: list[bool] = []
#: a pool's robots start cold together: the note is said by the first of them within this long (s)
_NOTE_WINDOW_S = 60.0


def _first_to_say_so() -> bool:
    """Whether no other process of this checkout said the note in the last few minutes (a pool of
    robots starts cold together; one line is enough): an exclusive marker file in the temp folder."""
    import hashlib  # noqa: PLC0415
    import tempfile  # noqa: PLC0415
    import time  # noqa: PLC0415 -- when the marker was made; display only

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    marker = os.path.join(tempfile.gettempdir(), f"ers7-compiling-{hashlib.sha1(root.encode()).hexdigest()[:12]}")
    try:
        if time.time() - os.path.getmtime(marker) < _NOTE_WINDOW_S:
            return False
        os.unlink(marker)
    except OSError:
        pass  # no marker yet (or another process removed it first)
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
    except OSError:
        return False  # another process made it first: it says so
    return True


def note_cold_cache(stream=None, module_file: str | None = None) -> bool:
    """Once a process, when a kernel is about to compile: say on ``stream`` (stderr) that the
    kernels compile now -- a cold start is otherwise a silent minute.  ``module_file``: the kernel
    module being loaded (said only if it has no cache); None: any of them.  Returns whether it
    said so."""
    import sys  # noqa: PLC0415

    if _COLD_NOTED:
        return False
    if module_file is None:
        cold = uncached_kernels()
    else:  # only the module being loaded: a kernel this run never uses has nothing to do with it
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        rel = os.path.relpath(os.path.abspath(module_file), root)
        cold = uncached_kernels(modules=(rel,)) if rel in KERNEL_MODULES else []
    if not cold:
        return False  # this kernel loads from the cache: nothing to say (yet)
    _COLD_NOTED.append(True)
    if not _first_to_say_so():
        return False
    print(f"ers7: compiling the kernels once on this machine ({COLD_COMPILE_NOTE}; "
          f"later runs load them from numba's cache)", file=sys.stderr if stream is None else stream, flush=True)
    return True


def warm_once(*kernels):
    """Decorator for a kernel module's ``warm()``: the function's calls (one per signature the
    stack uses, compiling or loading each kernel) run once a process, and every call returns
    ``{"first_call_s", "cached"}`` of that first run -- its seconds, and whether every one of
    ``kernels`` came from numba's cache rather than being compiled."""
    import functools  # noqa: PLC0415
    import sys  # noqa: PLC0415
    import time  # noqa: PLC0415 -- the first call's time is reported, not used

    def wrap(calls):
        first: dict = {}

        @functools.wraps(calls)
        def warm() -> dict:
            if not first:
                note_cold_cache(module_file=getattr(sys.modules.get(calls.__module__), "__file__", None))
                t0 = time.perf_counter()
                calls()
                hits = [sum(k.stats.cache_hits.values()) for k in kernels if hasattr(k, "stats")]
                first.update(first_call_s=round(time.perf_counter() - t0, 3), cached=bool(hits) and all(hits))
            return dict(first)
        return warm
    return wrap
