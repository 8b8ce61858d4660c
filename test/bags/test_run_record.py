"""RunRecord's compact stamped tables behave as the dicts they replace."""

import numpy as np
import pytest

from vessel_control.bags.run_record import RunRecord, StampedTable


def test_table_keeps_rows_sorted_and_the_last_of_a_repeated_stamp():
    table = StampedTable(3)
    reference = {}
    rng = np.random.default_rng(3)
    stamps = list(range(0, 1000, 10)) + [55, 5, 990, 10, 10, 2000, 0]   # late, repeated
    for stamp in stamps:
        row = rng.normal(size=3)
        table[stamp] = row
        reference[stamp] = row
    assert len(table) == len(reference)
    np.testing.assert_array_equal(table.stamps(), sorted(reference))
    for stamp, row in reference.items():
        assert stamp in table
        np.testing.assert_array_equal(table[stamp], row)
    assert 7 not in table
    picked = [0, 5, 55, 2000]
    np.testing.assert_array_equal(table.rows(picked), np.array([reference[s] for s in picked]))
    with pytest.raises(KeyError):
        table.rows([0, 7])
    latest, found = table.latest_rows([-1, 6, 2500])
    assert found.tolist() == [False, True, True]
    np.testing.assert_array_equal(latest[1:], [reference[5], reference[2000]])
    with pytest.raises(ValueError, match="3 values"):
        table[3000] = [1.0, 2.0]


def test_record_result_refuses_incomplete_steps():
    record = RunRecord(["e"])
    record.add_odometry(0, [0, 0, 0], [0, 0, 0])
    record.add_command(0, [1, 2, 3])
    record.add_internal("e", 0, [0, 0, 0])
    record.add_command(10, [1, 2, 3])           # no internal for this step
    assert record.has_step(0) and not record.has_step(10)
    assert record.result([0], 0).tau.tolist() == [[1.0, 2.0, 3.0]]
    with pytest.raises(ValueError, match="not fully recorded"):
        record.result([0, 10], 0)
    with pytest.raises(ValueError, match="no odometry"):
        late = RunRecord(["e"])
        late.add_odometry(5, [0, 0, 0], [0, 0, 0])
        late.add_command(0, [0, 0, 0])
        late.add_internal("e", 0, [0, 0, 0])
        late.result([0], 0)


def test_a_recording_that_started_mid_run_begins_at_its_first_complete_step():
    record = RunRecord(("e",))
    for stamp in (10, 20, 30, 40):
        record.add_command(stamp, [1.0, 2.0, 3.0])
        record.add_internal("e", stamp, [0.0, 0.0, 0.0])
    record.add_odometry(25, [0.0] * 3, [0.0] * 3)         # the first odometry came late
    record.add_applied(35, [0.0] * 3)                     # the disturbance later still
    assert record.from_first_complete([10, 20, 30, 40]) == [40]
    assert record.from_first_complete([]) == []
    assert record.from_first_complete([10, 20]) == []
