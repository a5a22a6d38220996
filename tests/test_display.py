"""Result objects in notebooks: ``_repr_html_`` is a well-formed table with the status, the key
numbers and the message (escaped); ``repr`` is one line with the same numbers."""

from __future__ import annotations

from html.parser import HTMLParser

import pytest

import aeroharvest as ah
from aeroharvest import display

CASE = "seed-quasi-steady"


class _Checker(HTMLParser):
    """Collects the text and checks that every tag is closed in order."""

    VOID = {"br", "hr", "img"}

    def __init__(self) -> None:
        super().__init__()
        self.open: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag not in self.VOID:
            self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open and self.open[-1] == tag, f"</{tag}> closes {self.open}"
        self.open.pop()

    def handle_data(self, data):
        self.text.append(data)


def _text_of(markup: str) -> str:
    checker = _Checker()
    checker.feed(markup)
    checker.close()
    assert not checker.open, f"unclosed tags {checker.open}"
    return " ".join(checker.text)


def _results():
    flutter = ah.flutter(CASE)
    run = ah.simulate(CASE, speed=2.1, t_end=20.0)
    search = ah.nonlinear_flutter_search(
        CASE,
        ah.SearchSettings(
            tolerance=1e-2, t_end=200.0, start_speed=1.9, speed_step=0.1, speed_tol=1e-2
        ),
    )
    return {
        "flutter": (flutter, flutter.status, [flutter.speed, flutter.frequency]),
        "time history": (run, run.status, [run.speed, len(run.t)]),
        "trajectory": (run.trajectory, "completed", [run.trajectory.steps]),
        "limit cycle": (
            cycle := ah.limit_cycle(CASE, speed=2.1),
            cycle.status,
            [cycle.period, cycle.amplitude["h"], cycle.power["P_e"]],
        ),
        "search": (search, search.status, [search.speed, search.hopf_speed]),
        "hopf": (point := ah.hopf(CASE), point.status, [point.value, point.frequency]),
        "branch": (
            branch := ah.continue_cycles(CASE, stop=2.05),
            branch.status,
            [len(branch.points), branch.linear_flutter_speed],
        ),
        "eigenvalues": (ah.eigenvalue_sweep(CASE, [1.0, 2.0]), None, [2]),
        "hysteresis": (
            march := ah.march(CASE, [2.05, 2.1], ah.MarchSettings(settle_time=400.0)),
            None,
            [float(march.up.max())],
        ),
        "boundary": (
            ah.hopf_boundary(CASE, "harvester.kappa", [2e-6, 8e-6]),
            None,
            [2],
        ),
    }


RESULTS = _results()


@pytest.mark.parametrize("kind", list(RESULTS))
def test_html_has_status_numbers_and_message(kind):
    result, status, numbers = RESULTS[kind]
    markup = result._repr_html_()
    text = _text_of(markup)
    assert "<table>" in markup
    assert type(result).__name__ in text
    if status is not None:
        assert status in text
    for number in numbers:
        assert display.format_value(number) in text
    assert result._summary().message[:40] in text


@pytest.mark.parametrize("kind", list(RESULTS))
def test_repr_is_one_line_with_the_numbers(kind):
    result, status, numbers = RESULTS[kind]
    text = repr(result)
    assert "\n" not in text and text.startswith(type(result).__name__ + "(")
    if status is not None:
        assert f"status={status!r}" in text
    for number in numbers:
        assert display.format_value(number) in text


def test_text_is_escaped():
    class Result:
        message = "<script>alert(1)</script> & more"

        def _summary(self):
            return display.Summary("Kind<>", "a<b", self.message, [("x<y", 1.5, "m&s")])

    markup = display.html_repr(Result())
    assert "<script>" not in markup and "&lt;script&gt;" in markup
    text = _text_of(markup)
    assert "a<b" in text and "x<y" in text and "m&s" in text and "Kind<>" in text


@pytest.mark.parametrize(
    ("value", "text"),
    [(None, "—"), (2.0167412345, "2.01674"), (3, "3"), (True, "True"), ({"h": 0.5}, "h = 0.5")],
)
def test_format_value(value, text):
    assert display.format_value(value) == text
