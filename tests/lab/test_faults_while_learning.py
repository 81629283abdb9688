"""Faults while learning (issue 13 item 5): the acquisition task's bus faults, a jitter that keeps
each frame ID in order (as a CAN sender's queue does), and a runtime that survives late frames."""

from __future__ import annotations

import can
import numpy as np
import pytest

from ers7.errors import ConfigError
from fieldsim.faults import BusFaults, FaultyBus
from lab.experiments.tasks import AcquisitionTask


class _Sink:
    def __init__(self):
        self.sent = []

    def send(self, msg, timeout=None):
        self.sent.append(msg)


def test_jitter_delays_frames_but_never_reorders_one_frame_id():
    sink = _Sink()
    bus = FaultyBus(sink, BusFaults(jitter_ticks=3), np.random.default_rng(0))
    for tick in range(200):
        bus.set_tick(tick)
        for fid in (0x030, 0x040):
            bus.send(can.Message(arbitration_id=fid, data=tick.to_bytes(4, "little"), is_fd=True,
                                 is_extended_id=False))
    bus.set_tick(400)  # everything still held comes out
    for fid in (0x030, 0x040):
        order = [int.from_bytes(m.data, "little") for m in sink.sent if m.arbitration_id == fid]
        assert order == list(range(200)), fid
    assert bus.stats.delayed > 100
    # across IDs a delayed frame may still be overtaken: the two streams interleave out of step
    both = [(m.arbitration_id, int.from_bytes(m.data, "little")) for m in sink.sent]
    assert any(a[1] > b[1] for a, b in zip(both, both[1:]))


def test_the_tasks_faults_become_the_scenarios_faults_table():
    t = AcquisitionTask(trials=2, gait="l1_a", drop_rate=0.05, jitter_ticks=3, silence_s=0.5, silence_every_s=10.0)
    sc = t.scenario_for(t.space.to_dict(t.space.initial))
    # a silence every 10 s up to the longest run: 2 trials x (60 s timeout + 10 s) + 60 s
    assert sc.faults == BusFaults(drop_rate=0.05, jitter_ticks=3,
                                  silences=tuple((10.0 * k, 0.5) for k in range(1, 21)))
    table = sc.to_tables()["faults"]
    assert (table["drop_rate"], table["jitter_ticks"], table["silences"][:2]) == (0.05, 3, [[10.0, 0.5], [20.0, 0.5]])
    clean = AcquisitionTask(trials=2, gait="l1_a")
    assert clean.scenario_for(clean.space.to_dict(clean.space.initial)).faults == BusFaults()
    assert "faults" not in clean.scenario.to_tables()


@pytest.mark.parametrize("kw, needle", [({"drop_rate": 1.5}, "task.drop_rate = 1.5"),
                                        ({"jitter_ticks": 2.5}, "task.jitter_ticks = 2.5"),
                                        ({"silence_s": 0.5, "silence_every_s": 0.2}, "task.silence_every_s = 0.2")])
def test_bad_fault_options_are_refused_by_name(kw, needle):
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        AcquisitionTask(trials=1, **kw)


def test_an_evaluation_under_loss_jitter_and_silences_completes_and_counts_them():
    # this one ended in "ball filter time went backward" before: a FrameReady that overtook a
    # delayed sample, and samples of a buffer already past, took the filter back in time
    t = AcquisitionTask(trials=2, gait="l1_a", drop_rate=0.05, jitter_ticks=3, silence_s=0.5, silence_every_s=10.0)
    r = t.report(t.space.to_dict(t.space.initial), 7)
    assert r["finished"] and r["trials"] == 2
    f = r["faults"]
    assert f["dropped_sent"] > 0 and f["delayed"] > 0 and f["silence_ticks"] > 0
    assert r["link_losses"] >= 1 and r["link_losses"] == r["link_restores"]
    assert r["rejected_by_reason"].get("old_counter", 0) == 0  # jitter no longer reorders an ID
    t.close()


def test_double_buffering_absorbs_jitter_below_a_buffer():
    # 0-24 ms on every body frame: the runtime hears each frame in the 8 ms frame it arrives in,
    # and its answer still lands before the buffer it fills plays (one buffer of lead)
    t = AcquisitionTask(trials=1, gait="l1_a", jitter_ticks=3)
    r = t.report(t.space.to_dict(t.space.initial), 3)
    assert r["faults"]["delayed"] > 1000
    assert r["body"]["missing_commands"] == 0 and r["body"]["late_commands"] == 0
    t.close()


def test_a_buffer_whose_newest_sample_was_lost_is_answered_from_an_older_one():
    t = AcquisitionTask(trials=1, gait="l1_a", drop_rate=0.05)
    r = t.report(t.space.to_dict(t.space.initial), 3)
    assert r["incomplete_buffers"] > 10
    # all but the buffers whose every sample pair was lost are still answered, before they play
    assert r["late_answers"] >= 0.9 * r["incomplete_buffers"]
    assert r["body"]["late_commands"] <= 0.02 * r["body"]["ticks"]
    t.close()
