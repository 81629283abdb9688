"""The lab: where the experimenter wires the robot and the world together.

The floors below know nothing of each other's insides: ``ers7`` is what an ERS-7 is (spec,
kinematics, errors, the bus contract), ``fieldsim`` the world and the robot's hardware,
``runtime``/``behaviors``/``vision`` the onboard software, ``learner`` the optimisers.  This
package is the roof over all of them, in rooms (``tests/test_layering.py`` holds which room may
import which):

* :mod:`lab.sim` -- the simulation session: scenarios as typed data, one module per scenario
  kind, the steppable :class:`~lab.sim.session.Session`, the run loops and their reports;
* :mod:`lab.media` -- what a run leaves behind and what reads it back: recordings, replay, MCAP
  export, video;
* :mod:`lab.experiments` -- robot learning: the learning tasks, the layered (chin-pinch)
  experiment and its report, beside the experiment files;
* :mod:`lab.gym` -- the Gymnasium environments;
* :mod:`lab.bench` -- the benchmarks;
* :mod:`lab.cli` -- the ``ers7`` command line, one ``add_*`` function per area;
* :mod:`lab.paths` (shipped scenarios and experiments by name) and :mod:`lab.process` (one core
  a robot), which every room may use.

Nothing below imports it.
"""
