"""Simulated sensors: the ``record`` command and the top-view RGB-D camera (docs/camera.md).

Above perception (whose simulated human it films) and the workcell (whose bench it renders);
the only part of the input side that needs Drake.
"""
