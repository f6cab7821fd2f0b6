"""Progress wherever stderr goes (twir_mj.progress): a line per tenth of the work off a terminal,
with the elapsed time and an estimate; nothing when quiet."""

from __future__ import annotations

import io

import pytest

from twir_mj.progress import LINE_STEPS, Progress, progress_bar, set_quiet


@pytest.fixture(autouse=True)
def _loud():
    set_quiet(False)
    yield
    set_quiet(False)


def test_off_a_terminal_one_line_per_tenth_and_one_at_the_end():
    out = io.StringIO()
    p = Progress("sweep", "run", 1000, stream=out, tty=False)
    for done in range(0, 1001, 7):
        p.set(done)
    p.set(1000)
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == LINE_STEPS
    shares = [int(line.split(": ")[1].split(" %")[0]) for line in lines]
    assert [s // 10 for s in shares] == list(range(1, 11))  # each line at the tenth it crossed
    assert lines[0].startswith("sweep: 10 % (") and "run), " in lines[0] and "elapsed" in lines[0] and "left" in lines[0]
    assert lines[-1].startswith("sweep: 100 % (1000/1000 run)") and "left" not in lines[-1]


def test_a_jump_past_several_tenths_writes_one_line():
    out = io.StringIO()
    p = Progress("run", "step", 100, stream=out, tty=False)
    p.set(35)
    p.set(35)
    assert out.getvalue().splitlines()[0].startswith("run: 35 % (35/100 step)")  # once, not once per tenth
    assert len(out.getvalue().splitlines()) == 1
    p.set(41)
    assert len(out.getvalue().splitlines()) == 2


def test_counted_work_advances_and_takes_its_total_late():
    out = io.StringIO()
    p = Progress("compare", "controller", stream=out, tty=False)
    p.advance()  # no total yet: nothing to say
    assert out.getvalue() == ""
    p.set(1, 2)
    p.advance()
    assert [line.split(" (")[0] for line in out.getvalue().splitlines()] == ["compare: 50 %", "compare: 100 %"]


def test_quiet_says_nothing_anywhere():
    set_quiet(True)
    for tty in (False, True):
        out = io.StringIO()
        p = Progress("run", "step", 10, stream=out, tty=tty)
        for i in range(11):
            p.set(i)
        p.close()
        assert out.getvalue() == ""


def test_on_a_terminal_a_bar_is_drawn_and_removed():
    out = io.StringIO()
    p = Progress("run", "step", 10, stream=out, tty=True)
    p.set(5)
    assert p._bar is not None and p._bar.n == 5 and out.getvalue().startswith("\rrun:")
    p.close()
    assert p._bar is None


def test_progress_bar_is_the_callback_pair():
    out = io.StringIO()  # not a terminal: plain lines
    update, close = progress_bar("run", "period", stream=out)
    update(1, 2)
    update(1, 2)  # no new tenth crossed: no new line
    update(2, 2)
    close()
    lines = out.getvalue().splitlines()
    assert [line.split(", ")[0] for line in lines] == ["run: 50 % (1/2 period)", "run: 100 % (2/2 period)"], lines
    assert lines[0].endswith(" left") and lines[1].endswith(" elapsed"), lines  # an estimate only while work is left


def test_quiet_is_the_commands_not_the_callers(tmp_path):
    """cli.main(["…", "--quiet"]) called from Python silences that command only."""
    from twir_mj.cli import main
    from twir_mj.progress import is_quiet

    assert main(["list", "robots", "--quiet"]) == 0
    assert not is_quiet()
