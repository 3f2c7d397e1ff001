"""The scheduler registry: names, aliases, options and clear errors (issue #4)."""

from __future__ import annotations

import pytest

from mrsched.errors import InputError
from mrsched.scheduling import SCHEDULERS, DartsScheduler, canonical_name, make_scheduler


def test_registry_holds_the_issue_names():
    assert set(SCHEDULERS) == {"fcfs", "rm", "mi", "darts", "darts-full", "oracle", "cmu"}


@pytest.mark.parametrize(
    ("given", "name"),
    [("FCFS", "fcfs"), ("rate-monotonic", "rm"), ("min_interference", "mi"), (" Darts ", "darts")],
)
def test_aliases_and_spelling(given, name):
    assert canonical_name(given) == name
    assert make_scheduler(given, true_p=[0.5, 0.5]).name == name


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(InputError) as e:
        make_scheduler("edf")
    msg = str(e.value)
    assert "edf" in msg and all(n in msg for n in SCHEDULERS) and "\n" not in msg


def test_oracle_needs_true_p():
    with pytest.raises(InputError, match="true_p"):
        make_scheduler("oracle")


def test_darts_options_from_strings_like_the_cli():
    s = make_scheduler("darts", epsilon="0.2", prior="2,3", discount="0.99", agents="4", shared="false")
    assert isinstance(s, DartsScheduler)
    assert (s.epsilon, s.prior, s.discount, s.agents, s.shared) == (0.2, (2.0, 3.0), 0.99, 4, False)


@pytest.mark.parametrize(
    "options",
    [
        {"epsilon": "2"},
        {"prior": "1"},
        {"discount": "0"},
        {"agents": "0"},
        {"agents": "2.5"},
        {"shared": "maybe"},
    ],
)
def test_bad_darts_options_raise_input_error(options):
    with pytest.raises(InputError):
        make_scheduler("darts", **options)


def test_unknown_option_is_an_input_error():
    with pytest.raises(InputError, match="takes no option"):
        make_scheduler("fcfs", epsilon=0.1)
    with pytest.raises(InputError, match="gamma"):
        make_scheduler("darts", gamma=0.9)
