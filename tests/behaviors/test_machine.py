"""The state-machine toolkit: transitions before actions, sim-time state_time, logging with
reasons, explicit failures, nested paths."""

from __future__ import annotations

import logging

import pytest

from behaviors.machine import (MAX_CHAIN, BehaviorError, Machine, MachineError, NoTransitionError,
                               State, Transition, UnknownStateError)
from ers7.errors import Ers7Error


def _door(calls):
    return Machine("door", [
        State("closed", [Transition("open", lambda v: v.state_time_s >= 1.0, "closed for 1 s")],
              action=lambda v: calls.append(("closed", v.t_s))),
        State("open", [Transition("closed", lambda v: v.state_time_s >= 0.5,
                                  lambda v: f"open for {v.state_time_s:.1f} s")],
              action=lambda v: calls.append(("open", v.t_s)),
              on_enter=lambda v: calls.append(("enter_open", v.t_s))),
    ], initial="closed")


def test_transitions_are_evaluated_before_the_action_and_logged_with_their_reason(caplog):
    calls = []
    m = _door(calls)
    with caplog.at_level(logging.INFO, logger="behaviors.machine"):
        for k in range(5):
            m.tick(k * 0.5)
    # At t = 1.0 the transition fires first, so the action that runs is open's, not closed's.
    assert calls[:4] == [("closed", 0.0), ("closed", 0.5), ("enter_open", 1.0), ("open", 1.0)]
    assert [(r.t_s, r.from_path, r.to_path, r.reason) for r in m.log] == [
        (1.0, "door/closed", "door/open", "closed for 1 s"),
        (1.5, "door/open", "door/closed", "open for 0.5 s"),
    ]
    assert "door/closed -> door/open: closed for 1 s" in caplog.text
    assert m.log[0].to_dict() == {"t_s": 1.0, "from": "door/closed", "to": "door/open",
                                  "reason": "closed for 1 s"}


def test_state_time_comes_from_the_sim_times_given_not_the_wall_clock():
    m = _door([])
    m.tick(100.0)
    m.tick(100.25)
    assert m.state_time_s() == 0.25
    m.tick(101.0)   # 1 s of sim time in "closed", however long the test took
    assert m.state == "open" and m.state_time_s() == 0.0


def test_time_running_backward_or_not_finite_is_an_error():
    m = _door([])
    m.tick(2.0)
    with pytest.raises(ValueError, match="ran backward: 1.0 s after 2.0 s"):
        m.tick(1.0)
    with pytest.raises(ValueError, match="finite"):
        m.tick(float("nan"))


def test_unknown_states_fail_at_construction_and_in_goto_naming_the_valid_ones():
    with pytest.raises(UnknownStateError, match=r"'ajar' is not a state; valid: closed"):
        Machine("door", [State("closed", [Transition("ajar", lambda v: True, "x")])], "closed")
    with pytest.raises(UnknownStateError, match="initial state 'open'"):
        Machine("door", [State("closed")], "open")
    m = _door([])
    with pytest.raises(UnknownStateError, match="goto target 'locked'.*valid: closed, open"):
        m.goto("locked", 0.0, "why not")
    with pytest.raises(ValueError, match="duplicate state 'a'"):
        Machine("m", [State("a"), State("a")], "a")


def test_a_decision_state_with_no_applicable_transition_fails_explicitly():
    flag = {"go": False}
    m = Machine("m", [
        State("choose", [Transition("x", lambda v: flag["go"], "go")], decision=True),
        State("x"),
    ], initial="choose")
    with pytest.raises(NoTransitionError, match=r"m/choose: decision state with no applicable "
                                                r"transition at t = 0.500 s \(checked \['x'\]\)"):
        m.tick(0.5)
    flag["go"] = True
    m.tick(0.6)
    assert m.path == "m/x"


def test_a_transition_loop_within_one_tick_is_an_error_not_a_hang():
    m = Machine("m", [State("a", [Transition("b", lambda v: True, "ping")]),
                      State("b", [Transition("a", lambda v: True, "pong")])], "a")
    with pytest.raises(MachineError, match=f"more than {MAX_CHAIN} transitions in one tick"):
        m.tick(0.0)


def test_behaviour_errors_are_ers7_errors_so_the_cli_reports_them():
    assert issubclass(BehaviorError, Ers7Error)
    with pytest.raises(Ers7Error):
        Machine("door", [State("closed")], "open")


def test_nested_machines_have_an_inspectable_path_share_the_log_and_report_done():
    inner = Machine("approach", [
        State("walk", [Transition("slow", lambda v: v.state_time_s >= 0.1, "near")]),
        State("slow", [Transition("arrived", lambda v: v.state_time_s >= 0.1, "there")]),
        State("arrived", final=True),
    ], initial="walk")
    outer = Machine("acquire", [
        State("search", [Transition("approach", lambda v: v.state_time_s >= 0.1, "ball seen")]),
        State("approach", [Transition("search", lambda v: v.sub_done, "sub-machine done")],
              sub=inner),
    ], initial="search")
    assert outer.path == "acquire/search"
    paths = []
    for k in range(6):
        outer.tick(k * 0.125)
        paths.append(outer.path)
    assert paths == ["acquire/search", "acquire/approach/walk", "acquire/approach/slow",
                     "acquire/approach/arrived", "acquire/search", "acquire/approach/walk"]
    # A state holding a sub-machine is logged as entered before its sub-machine starts.
    assert [(r.from_path, r.to_path) for r in outer.log] == [
        ("acquire/search", "acquire/approach"),
        ("acquire/approach/walk", "acquire/approach/slow"),
        ("acquire/approach/slow", "acquire/approach/arrived"),
        ("acquire/approach/arrived", "acquire/search"),
        ("acquire/search", "acquire/approach")]
    assert inner.log is outer.log
    assert outer.log[2].reason == "there"
    # Leaving and re-entering restarts the sub-machine at its initial state.
    assert outer.path.endswith("/walk")


def test_bad_definitions_are_refused_with_the_bad_value():
    with pytest.raises(ValueError, match="State.name = 'a/b'"):
        State("a/b")
    with pytest.raises(ValueError, match="decision state 'd' has no transitions"):
        State("d", decision=True)
    with pytest.raises(ValueError, match="reason = ''"):
        Transition("x", lambda v: True, "")
    with pytest.raises(ValueError, match="when = 3 is not callable"):
        Transition("x", 3, "r")
