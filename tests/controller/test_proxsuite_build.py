"""ProxSuite's reproducible build: one answer per QP, whatever its memory's alignment."""

import os
import subprocess
import sys

import numpy as np

from controller_pkg.qp.proxsuite_build import build_name, proxsuite

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _build_in_a_fresh_process(value: str) -> str:
    env = {**os.environ, "QP_REPRODUCIBLE": value}
    out = subprocess.run([sys.executable, "-c", "from controller_pkg.qp.proxsuite_build import "
                          "build_name; print(build_name())"], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip()


def _cpu_has_avx2() -> bool:
    out = subprocess.run([sys.executable, "-c", "from proxsuite import instructionset; "
                          "print(instructionset.has_AVX2())"], capture_output=True, text=True,
                         check=True)
    return out.stdout.strip() == "True"


def test_the_suite_runs_the_generic_build_and_the_variable_selects_it():
    assert os.environ["QP_REPRODUCIBLE"] == "1"  # tests/conftest.py
    assert build_name() == "proxsuite_pywrap"
    assert _build_in_a_fresh_process("1") == "proxsuite_pywrap"
    if _cpu_has_avx2():  # without the variable proxsuite picks its widest build
        assert _build_in_a_fresh_process("0") in ("proxsuite_pywrap_avx2",
                                                  "proxsuite_pywrap_avx512")


def test_fresh_solvers_give_one_answer_to_one_qp():
    # a dense QP of the controller's size (62 unknowns, 12 equalities, 72 rows); with the AVX
    # builds, fresh solver objects alternated between two answers 4e-11 apart on such a QP
    rng = np.random.default_rng(3)
    n, n_eq, n_in = 62, 12, 72
    M = rng.standard_normal((n, n))
    H = M @ M.T + np.eye(n)
    g, A = rng.standard_normal(n), rng.standard_normal((n_eq, n))
    b, C = rng.standard_normal(n_eq), rng.standard_normal((n_in, n))
    l, u = -rng.uniform(0.0, 1.0, n_in), rng.uniform(0.0, 1.0, n_in)
    answers, solvers = set(), []
    for _ in range(12):
        qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        solvers.append(qp)  # kept alive: each new one gets new memory
        qp.settings.eps_abs = 1e-9
        qp.init(H, g, A, b, C, l, u)
        qp.solve()
        assert qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        answers.add(qp.results.x.tobytes())
    assert len(answers) == 1
