"""The rig wing: the studies made on the 2-DOF test rig, one module a job.

The rig itself is the core's: its specification and how it carries a vehicle
(:mod:`quartercar_mj.rig_spec`, which ``RunSpec`` needs) and its MuJoCo model
(:mod:`quartercar_mj.plants.rig`). This package uses them, and nothing of the core uses it
(tests/test_layers.py):

* :mod:`~quartercar_mj.rig.drive`: shaker drive files, a road turned into what the shaker plays;
* :mod:`~quartercar_mj.rig.plan`: the validation's test plan and its constants;
* :mod:`~quartercar_mj.rig.checks`: every check against the rig's limits, and the sine-dwell modal test;
* :mod:`~quartercar_mj.rig.cases`: running one case (car, rig, mechanism runs);
* :mod:`~quartercar_mj.rig.validate`: the whole validation, :func:`~quartercar_mj.rig.validate.validate_rig`;
* :mod:`~quartercar_mj.rig.sizing`: sizing the rig for a test plan;
* :mod:`~quartercar_mj.rig.report`: the Markdown reports, ``VALIDATION.md`` and ``SIZING.md``;
* :mod:`~quartercar_mj.rig.toml`: rig files and test plans, read and written.

Importing the package imports none of them (``import quartercar_mj`` stays cheap).
"""
