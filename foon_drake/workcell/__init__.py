"""The YuMi workcell in Drake: the model, the bench, the stock zone, the 3x3 grid, the blocks.

* :mod:`~foon_drake.workcell.layout` - ``plans/workcell.yaml`` as frozen dataclasses (no Drake);
* :mod:`~foon_drake.workcell.model` - facts about ``models/yumi`` (joint names, limits);
* :mod:`~foon_drake.workcell.scene` - simulation and planning scenes, named frames, block poses;
* :mod:`~foon_drake.workcell.grasps` - top-down grasps;
* :mod:`~foon_drake.workcell.reach` - collision-free IK and the reachability table;
* :mod:`~foon_drake.workcell.viz` - a standalone Meshcat HTML of the workcell.

Importing this package does not import pydrake; the Drake modules do.
"""
