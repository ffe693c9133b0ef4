"""Shared test configuration: headless matplotlib; helpers shared by the tests."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
# The model's matrices are tiny: multithreaded BLAS only adds contention on a
# 2-core machine (the suite runs ~2x faster single-threaded).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")


def assert_cli_fails_with_one_line(argv, capsys):
    """Run ``flexctl <argv>`` in-process: exit status 2 and a one-line error, no traceback."""
    from flexctl.cli import main

    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and "Traceback" not in err[0], err


def require_numba():
    """The numba module, for the tests of the compiled engines (``engine="numba"``).

    numba is in the ``dev`` extra, so ``pip install -e ".[dev]" && pytest`` runs these tests. Where
    it is missing they are skipped (a user's ``pip install -e .`` plus pytest), except on CI (the
    environment variable ``CI`` set, as every CI service does): there a missing numba means the
    install step lost the extra, and about 900 lines of kernels would go untested — the tests fail.
    """
    import pytest

    try:
        import numba
    except ImportError:
        if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
            pytest.fail("numba is not installed, but CI is set: the numba engine tests must run on CI "
                        '(numba is in the dev extra: pip install -e ".[dev]")', pytrace=False)
        pytest.skip('numba not installed (pip install -e ".[dev]" or flexctl[fast])', allow_module_level=True)
    return numba
