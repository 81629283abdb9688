"""Media and logs: what a run leaves behind and what reads it back.

:mod:`lab.media.recording` (bus logs, camera frames, ground truth, the run's meta),
:mod:`lab.media.replay` (the runtime against a recorded log), :mod:`lab.media.export` (MCAP for
Foxglove), :mod:`lab.media.video` (the camera beside a top-down field view),
:mod:`lab.media.buslog` (one node's side of a bus log).
"""
