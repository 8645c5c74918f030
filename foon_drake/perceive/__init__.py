"""Perception: recordings of part and hand poses -> demonstrations (docs/recordings.md).

* :mod:`~foon_drake.perceive.tracks` - the in-memory recording, checked on input;
* :mod:`~foon_drake.perceive.csvformat`, :mod:`~foon_drake.perceive.bagformat` - CSV and
  ROS 2 bags (sqlite3 and MCAP, via ``rosbags``), read and write;
* :mod:`~foon_drake.perceive.segment` - tracks -> the steps of a demonstration;
* :mod:`~foon_drake.perceive.recorder` - a demonstration -> a recording a human could make;
* :mod:`~foon_drake.perceive.review` - the review page; :mod:`~foon_drake.perceive.taught` -
  carried paths as Cartesian taught trajectories.

Like the task level, this package never imports pydrake.
"""
