"""Which of ProxSuite's compiled builds the process uses: the fastest, or a reproducible one.

The proxsuite 0.8 wheel ships three builds of its solvers (generic x86-64, AVX2, AVX-512) and
``import proxsuite`` loads the widest the CPU has. The vectorised builds give results that
depend on where their working memory happens to lie (aligned to 32 or 64 bytes, or not): the
same QP solved twice by two fresh solver objects in one process alternated between two
answers 4e-11 apart, so two lockstep runs of one scenario, in two processes, left each other
at machine precision after some hundred cycles, and a run that fell fell differently. The
generic build gave one answer every time, and bit-identical ground truth over a whole falling
run (4 s, two processes side by side); its warm-started solves took 0.41 ms against 0.30
(AVX2) and 0.33 (AVX-512) on JVRC-1 (one machine, 559 solves each).

``QP_REPRODUCIBLE=1`` in the environment, before proxsuite is first imported, selects the
generic build (lockstep evaluation: run_scenario without --realtime, the test suite and the
campaign set it); otherwise proxsuite's own choice stands (a robot in real time).
"""

import os
import sys
import types

#: The environment variable that asks for the reproducible build.
REPRODUCIBLE_ENV = "QP_REPRODUCIBLE"


def reproducible_requested() -> bool:
    """Whether the environment asks for the reproducible (generic) build."""
    return os.environ.get(REPRODUCIBLE_ENV, "") not in ("", "0", "false", "False")


def _load():
    if reproducible_requested() and "proxsuite" not in sys.modules:
        # proxsuite/__init__.py picks its build from proxsuite.instructionset's checks: answer
        # them "no vector extension" (proxsuite 0.8's loader; a test checks the build loaded)
        checks = types.ModuleType("proxsuite.instructionset")
        checks.has_AVX512F = checks.has_AVX2 = lambda: False
        sys.modules["proxsuite.instructionset"] = checks
        try:
            import proxsuite
        finally:
            del sys.modules["proxsuite.instructionset"]
        return proxsuite
    import proxsuite

    return proxsuite


proxsuite = _load()


def build_name() -> str:
    """The name of the build loaded (``proxsuite_pywrap`` is the generic one)."""
    return proxsuite._submodule.__name__.rsplit(".", 1)[-1]
