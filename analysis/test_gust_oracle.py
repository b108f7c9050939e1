"""analysis/gust_oracle.py without a run: the oracle's push is the simulator's, the oracle leaves the
agents as it found them (a Dask worker runs several cases), and the table marks a point only when
both of the gust row's bounds are met. Pure and fast (its block: tests/test_doc_blocks.py)."""
import pytest

from cpf_agent import agent_core, controller
from cpf_tools import doc_blocks as _blocks

oracle = _blocks.load_script('analysis/gust_oracle.py')


def test_the_push_is_config_gust_yaml_s():
    b = oracle.pusher()
    assert b(18.99) is None and b(21.01) is None
    assert b(20.0) == pytest.approx((0.0, 2.0, 0.0), abs=1e-12)          # the peak, 2 N on 1 kg, east
    assert b(19.5)[1] == pytest.approx(1.0, abs=1e-12)                    # half way up the 1 - cos


def test_the_oracle_is_taken_out_again_even_after_an_error():
    before = agent_core.AgentCore.step, controller.PathFollower.compute
    with pytest.raises(RuntimeError):
        with oracle.oracle(1.0, 0.0):
            assert agent_core.AgentCore.step is not before[0]
            raise RuntimeError('a failed run')
    assert (agent_core.AgentCore.step, controller.PathFollower.compute) == before


def test_the_table_marks_only_a_point_meeting_both_bounds():
    row = dict(acc=1.0, lead=0.0, load_error_rmse=0.01, path_error_rmse=0.01, tension_spread_mean=0.05)
    rows = [dict(row, load_error_max=0.029, tension_spread_max=0.24),
            dict(row, load_error_max=0.029, tension_spread_max=0.26),
            dict(row, load_error_max=0.031, tension_spread_max=0.10)]
    lines = oracle.table(rows).splitlines()[2:]
    assert ['(both met)' in line for line in lines] == [True, False, False]
