"""The lab: where the experimenter wires the robot and the world together.

The floors below know nothing of each other's insides: ``ers7`` is what an ERS-7 is (spec,
kinematics, errors, the bus contract), ``fieldsim`` the world and the robot's hardware,
``runtime``/``behaviors``/``vision`` the onboard software, ``learner`` the optimisers.  This
package is the roof over all of them: the ``ers7`` command line (:mod:`lab.cli`), scenario files
(:mod:`lab.sim.scenario`), assembling a scenario's two sides (:mod:`lab.sim.assembly`), the run loops and
their reports (:mod:`lab.sim.run`, :mod:`lab.sim.reports`), recording and replay (:mod:`lab.media.recording`,
:mod:`lab.media.replay`), video (:mod:`lab.media.video`), the robot learning tasks (:mod:`lab.experiments.tasks`) and the
benches (:mod:`lab.bench`).  Nothing below imports it (``tests/test_layering.py``).
"""
