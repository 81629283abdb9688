"""The link seals a buffer's JointCommands as rows: one a target row, each with its frame."""

from __future__ import annotations

import numpy as np
import pytest

from ers7 import spec
from ers7.contract.bus import open_bus
from ers7.contract.endpoint import joint_bounds_rad
from fieldsim.node import VirtualERS7
from lab.sim.run import lockstep_buffer
from runtime.link import Link


class Targets:
    """A controller that answers every buffer with ``make(measured angles)``."""

    finished = False

    def __init__(self, make):
        self.make = make

    def update(self, inp):
        return self.make(inp.joints.angles_rad)

    def on_link_lost(self):
        pass

    def on_link_restored(self):
        pass


def _run(make, buffers=4):
    with open_bus("local:rows") as b1, open_bus("local:rows") as b2:
        node = VirtualERS7(b1, np.random.default_rng(0))
        link = Link(b2, Targets(make))
        for _ in range(buffers):
            lockstep_buffer(node, link, 0.0)
        return node, link


@pytest.mark.parametrize("beyond", [9.0, -9.0])
def test_setpoints_beyond_the_bus_range_arrive_clipped_to_it(beyond):
    # before 2026-12-22 they were clipped to the DBC's 2.3562 rad, which decodes as
    # 2.3562000000000003: the body refused every such frame as out of range
    node, link = _run(lambda q: np.full((spec.FRAMES_PER_BUFFER, spec.JOINT_COUNT), beyond))
    assert link.stats.commands == 4 * spec.FRAMES_PER_BUFFER
    assert node.validator.rejected_total == 0 and node.stats.missing_commands == 0
    # the last buffer's commands wait to be played: its four frames, each at the bus's bound
    assert sorted(node._commands) == list(range(node.tick, node.tick + spec.FRAMES_PER_BUFFER))
    lo, hi = joint_bounds_rad("JointCommand")
    assert all(np.array_equal(c, hi if beyond > 0 else lo) for c in node._commands.values())
    assert np.all(hi <= np.array(node.codec.message("JointCommand").maximums[1:16]))
    assert np.all(hi > 2.356)


def test_fewer_rows_command_their_frames_only():
    node, link = _run(lambda q: np.tile(q, (2, 1)))
    assert link.stats.commands == 2 * 4
    assert sorted(node._commands) == [node.tick, node.tick + 1]
    assert node.stats.missing_commands == 2 * 3  # two frames of each played commanded buffer but the first


def test_targets_of_a_wrong_shape_are_refused_by_their_shape():
    with pytest.raises(ValueError, match=r"controller targets of shape \(15,\)"):
        _run(lambda q: q, buffers=1)
    with pytest.raises(ValueError, match=r"controller targets of shape \(4, 14\)"):
        _run(lambda q: np.zeros((4, 14)), buffers=1)


def test_more_samples_than_a_buffer_are_all_sent_in_order_with_their_sensors():
    # a body whose buffer came late samples more frames than a buffer's before its next Sync:
    # both row arrays grow, and every (JointState, Sensors) pair goes out, oldest first
    with open_bus("local:rows6") as b1, open_bus("local:rows6") as b2:
        node = VirtualERS7(b1, np.random.default_rng(0))
        for _ in range(5):
            node._sample()
            node.tick += 1
        node.tick = 8  # the next buffer boundary
        node.publish_buffer()
        got = []
        while (m := b2.recv(0.0)) is not None:
            got.append(m)
        state, sensors = node.codec.message("JointState"), node.codec.message("Sensors")
        pairs = [(m.arbitration_id, node.codec.decode(m.arbitration_id, m.data)) for m in got[1:]]
        assert [fid for fid, _ in pairs] == [state.frame_id, sensors.frame_id] * 6
        assert [v["tick"] for _, v in pairs] == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 8, 8]
