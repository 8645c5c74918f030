"""The TIMED.json contract between the motion level and execution (docs/motion.md).

* :mod:`~foon_drake.timed.results` - a planned task (:class:`TimedPlan`, :class:`StepResult`,
  :class:`GraspEvent`, :class:`ScheduleInfo`) and what it needs of the motion level's objects;
* :mod:`~foon_drake.timed.writer` - a planned task -> the document;
* :mod:`~foon_drake.timed.reader` - the file -> a validated :class:`TimedPlanFile`.

Both motion/ (writes) and execute/ (reads) import it; it imports neither.
"""
