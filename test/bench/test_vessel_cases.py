"""The real-vessel cases of ``python -m benchmarks vessels``: their rows, two of them run."""

import types

from benchmarks import vessels


def test_every_case_names_a_target():
    assert len(vessels.CASES) == 22
    for case, arguments in vessels.CASES:
        assert callable(case) and isinstance(arguments, tuple)


def test_a_case_reports_its_measure_against_its_target():
    name, target, measured, met = vessels.supply_ideal(10.0)
    assert "ideal actuators, 10 Hz" in name and "0.1 m" in target
    position = float(measured.split(" m")[0])
    assert met is True and 0.0 < position < 0.1


def test_a_case_that_misses_says_so(monkeypatch, tmp_path, capsys):
    # The table marks a miss and counts it (every shipped case meets its target today).
    missed = ("a case", "within 1 m", "2 m", False)
    monkeypatch.setattr(vessels, "CASES", [(lambda: missed, ()), (vessels.supply_ideal, (10.0,))])
    out = tmp_path / "vessels.md"
    assert vessels.run_command(types.SimpleNamespace(out=str(out))) == 0
    text = out.read_text(encoding="utf-8")
    assert "| a case | within 1 m | 2 m | **no** |" in text and "1 of 2 targets met" in text
    assert "(missed)" in capsys.readouterr().out


def test_the_long_delay_case_is_held_with_the_rules_observer():
    name, _, measured, met = vessels.ellipse_delay(10)
    position = float(measured.split(" m")[0])
    assert "10 periods" in name and met is True and 0.0 < position <= 0.05


def test_the_least_return_time_is_the_bang_bang_time_of_a_free_mass():
    # No damping, no current: accelerate half the way and brake the other half,
    # t = 2 sqrt(d m / F).
    assert abs(vessels.least_return_time(1.0, 1e-12, 2.0, 0.0, 8.0, dt=1e-4) - 4.0) < 1e-3
    # Damping and an opposing current only lengthen it.
    slower = vessels.least_return_time(1.0, 0.1, 2.0, 0.5, 8.0, dt=1e-3)
    assert 4.0 < slower < 6.0
