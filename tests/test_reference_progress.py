"""Progress reporting (reference/progress.py), the one helper of both engines' command lines."""
import io

import pytest

from reference.progress import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_plain_lines_in_a_file_with_percentage_and_eta_and_no_carriage_return():
    stream = io.StringIO()
    bar = Progress(1000, "run", stream=stream)
    for done in range(0, 1001, 7):
        bar.update(done, 1000)
    bar.update(1000, 1000)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue()
    percent = [int(line.split(": ")[1].split("%")[0]) for line in lines]
    assert [p // 10 for p in percent] == list(range(1, 11))  # one line per tenth, at the first update past it
    assert all("ETA" in line and "steps/s" in line for line in lines)
    assert lines[-1].startswith("run: 100% (1000/1000 steps)")


def test_a_terminal_gets_a_bar_and_disabled_progress_writes_nothing():
    pytest.importorskip("tqdm")
    assert Progress(10, "run", stream=Terminal()).bar is not None
    stream = Terminal()
    quiet = Progress(10, "run", enabled=False, stream=stream)
    quiet.update(10)
    quiet.close()
    assert quiet.bar is None and stream.getvalue() == ""
