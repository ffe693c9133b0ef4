"""``flexctl compare`` runs without python-control; the API still returns its objects (issue 13, item 5)."""

import subprocess
import sys

import numpy as np
import pytest

import flexctl
from flexctl._lazy import LazyModule, is_control
from flexctl._trace import ResponseMap, Trace

#: A meta-path finder that refuses ``import control``, installed before anything forks: the
#: compare workers and savers inherit it, so an import of python-control anywhere fails the run.
_BLOCK = """
import sys
class _NoControl:
    def find_spec(self, name, path=None, target=None):
        if name == "control" or name.startswith("control."):
            raise ImportError("python-control was imported")
        return None
sys.meta_path.insert(0, _NoControl())
"""


def _run(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)


def test_cli_compare_does_not_import_control(tmp_path):
    out = tmp_path / "cmp"
    code = (_BLOCK + "from flexctl.cli import main\n"
            f"rc = main(['compare', '--out', {str(out)!r}, '--tf', '1', '--quiet'])\n"
            "print(rc, 'control' in sys.modules, 'scipy.signal' in sys.modules)\n"
            "try:\n    import control\nexcept ImportError:\n    print('blocked')\n")
    r = _run(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[-4:] == ["0", "False", "False", "blocked"]   # the finder was active
    names = {p.name for p in out.iterdir()}
    assert {"metrics.csv", "claims.csv", "fig4_tracking_consistent.png", "fig7_errors_paper.png"} <= names


def test_compare_responses_are_time_response_data():
    import control as ct

    res = flexctl.compare(tf=1.0, figures=False, controllers=["PD only", "fuzzy (PI+D)^2"],
                          plant="paper", workers=0)
    assert isinstance(res.responses, ResponseMap)
    key = ("paper", "PD only")
    r = res.responses[key]
    assert isinstance(r, ct.TimeResponseData)
    assert res.responses[key] is r                      # built once
    assert set(res.responses) == {key, ("paper", "fuzzy (PI+D)^2")}
    assert all(isinstance(v, ct.TimeResponseData) for v in res.responses.values())
    assert "theta" in r.output_labels and r.time[-1] == pytest.approx(1.0)
    # the metrics were measured on the arrays the response holds
    np.testing.assert_equal(flexctl.step_metrics(r, 1.0, residual_after=0.5).as_dict(),
                            res.metrics[key].as_dict())


def test_batch_trace_is_the_response_without_control():
    b = flexctl.simulate_batch("pd", link=flexctl.paper_link(), tf=0.5, params={"reference": [1.0, 0.5]},
                               outputs="all")
    tr, resp = b.trace(1), b.response(1)
    assert isinstance(tr, Trace) and not isinstance(tr, type(resp))
    np.testing.assert_array_equal(tr.time, resp.time)
    np.testing.assert_array_equal(tr.outputs, resp.outputs)
    np.testing.assert_array_equal(tr.inputs, np.atleast_2d(resp.inputs))
    assert tr.output_labels == list(resp.output_labels)
    assert list(resp.input_labels) == ["theta_ref"] and resp.sysname == "batch_pd[1]"
    np.testing.assert_equal(flexctl.step_metrics(tr, 0.5).as_dict(),
                            flexctl.step_metrics(resp, 0.5).as_dict())
    with pytest.raises(TypeError, match="control.TimeResponseData"):
        flexctl.step_metrics({"time": tr.time}, 0.5)


@pytest.mark.parametrize("link", [flexctl.paper_link(), flexctl.FlexibleLink(),
                                  flexctl.FlexibleLink(n_modes=2)], ids=["paper", "n1", "n2"])
@pytest.mark.parametrize("dt", [1e-3, 5e-3, 2e-2])
def test_link_substeps_equal_the_nlsys_rule(link, dt):
    from flexctl.sampling import rk4_substeps
    from flexctl.sim.batch import _link_substeps

    assert _link_substeps(link, dt) == rk4_substeps(link.nonlinear(), dt)


def test_lazy_module_and_is_control():
    code = ("import sys\nfrom flexctl._lazy import control as ct, is_control\n"
            "print('control' in sys.modules, is_control(1.0, 'StateSpace'), 'control' in sys.modules)\n"
            "ss = ct.ss([[0.0]], [[1.0]], [[1.0]], 0)\nimport control\n"
            "print(ct.StateSpace is control.StateSpace, is_control(ss, 'StateSpace', 'TransferFunction'))\n")
    r = _run(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False", "False", "True", "True"]
    lazy = LazyModule("control")
    assert "control" in repr(lazy)
    assert not is_control(np.zeros(2), "StateSpace")
