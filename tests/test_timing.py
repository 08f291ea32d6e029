import pytest

from kinema.timing import FixedStep, ManualClock, RealClock, calc_movement, seconds_to_ticks, ticks_to_seconds


def test_calc_movement_t2_1():
    assert calc_movement(16, 64.0) == pytest.approx(1.024)
    assert calc_movement(1000, 64) == pytest.approx(64)


def test_manual_clock():
    c = ManualClock()
    assert c.now() == 0.0
    c.advance(0.5)
    c.advance(0.25)
    assert c.now() == 0.75
    with pytest.raises(ValueError):
        c.advance(-1)


def test_real_clock_is_monotonic():
    c = RealClock()
    a, b = c.now(), c.now()
    assert 0 <= a <= b


def test_fixed_step_accumulates_and_caps():
    acc = FixedStep(dt=1 / 240, max_steps=8)
    assert acc.advance(4 / 240) == 4
    assert acc.advance(0.5 / 240) == 0
    assert acc.alpha == pytest.approx(0.5)
    assert acc.advance(0.5 / 240) == 1
    assert acc.advance(1.0) == 8  # slow frame: capped, the rest dropped
    assert acc.dropped > 0
    with pytest.raises(ValueError):
        FixedStep(0)


def test_tick_conversions():
    assert ticks_to_seconds(4800, 4800) == 1.0
    assert seconds_to_ticks(1.5, 4800) == 7200
    assert ticks_to_seconds(500) == 0.5  # default: the book's milliseconds
