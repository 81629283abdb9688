"""The reports of a run: what the body node and the robot's link counted, as JSON-ready dicts."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from runtime.controller import RobotController


def body_report(node) -> dict:
    st = node.stats
    return {
        "ticks": st.ticks,
        "buffers": st.buffers,
        "robot_time_s": round(node.sim_time_s, 3),
        "commands": st.commands,
        "late_commands": st.late_commands,
        "late_buffers": st.late_buffers,
        "missing_commands": st.missing_commands,
        "overruns": st.overruns,
        "lockstep_timeouts": st.lockstep_timeouts,
        "servo_clamped_commands": node.servos.clamped_commands,
        "rejected_frames": node.validator.rejected_total,
        "rejected_by_reason": dict(node.validator.rejected),
        "frames_lost": node.validator.counters.frames_lost,  # end-to-end counter steps over lost frames
        "tx_errors": st.tx_errors,
        # real time only, as the latency figures: a lockstep body supervises by its lockstep timeout
        **({"runtime_losses": st.runtime_losses} if node.clock == "realtime" else {}),
        **st.latency_summary(),
    }


def robot_report(link, controller: RobotController) -> dict:
    out = dict(controller.report_dict())
    st = link.stats
    out.update({
        "finished": bool(controller.finished),
        "rejected_frames": link.validator.rejected_total,
        "rejected_by_reason": dict(link.validator.rejected),
        "frames_lost": link.validator.counters.frames_lost,  # end-to-end counter steps over lost frames
        "link_losses": st.link_losses,
        "link_restores": st.link_restores,
        "incomplete_buffers": st.incomplete_buffers,
        "stale_samples": st.stale_samples,
        "late_answers": st.late_answers,
        "tx_errors": st.tx_errors,
    })
    return out


