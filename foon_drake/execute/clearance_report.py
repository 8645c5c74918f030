"""What ``foon-drake clearance`` reports: the closest pair of each class over the samples,
the first violation and the summary (foon_drake.execute.clearance measures them).
"""

from __future__ import annotations

from dataclasses import dataclass, field

ARM_ARM, ARM_ENV, SELF, CONTACT = "arm-arm", "arm-environment", "self", "contact"
CLASSES = (ARM_ARM, ARM_ENV, SELF, CONTACT)


@dataclass(frozen=True)
class PairMinimum:
    """The closest pair of one class over the samples (``t`` None: none within the cap)."""

    distance: float  # m
    t: float | None = None
    body_a: str | None = None
    body_b: str | None = None

    @property
    def measured(self) -> bool:
        return self.t is not None

    def to_json(self) -> dict:
        return {
            "distance_mm": round(self.distance * 1000, 4),
            "t": None if self.t is None else round(self.t, 4),
            "bodies": None if self.t is None else [self.body_a, self.body_b],
        }


@dataclass(frozen=True)
class Violation:
    """A pair closer than it may be at one sample."""

    kind: str  # one of CLASSES
    t: float
    body_a: str
    body_b: str
    distance: float  # m (negative: penetration)
    limit: float  # m: it must stay above this

    def line(self) -> str:
        if self.kind == CONTACT:
            need = f"in contact by design, penetration at most {-self.limit * 1000:.2f} mm"
        else:
            need = f"{self.kind}, needs more than {self.limit * 1000:.2f} mm"
        return (
            f"t={self.t:.3f} s: {self.body_a} / {self.body_b} "
            f"{self.distance * 1000:.2f} mm ({need})"
        )

    def to_json(self) -> dict:
        return {
            "class": self.kind,
            "t": round(self.t, 4),
            "bodies": [self.body_a, self.body_b],
            "distance_mm": round(self.distance * 1000, 4),
            "limit_mm": round(self.limit * 1000, 4),
            "line": self.line(),
        }


@dataclass
class ClearanceReport:
    """What :func:`check_clearance` measured."""

    task: str
    source: str
    clearance: float  # m, layout.clearance.check
    contact_tolerance: float  # m
    cap: float  # m
    rate_hz: float | None  # None: the file's samples
    t_start: float
    t_end: float
    samples: int
    minima: dict[str, PairMinimum]
    violations: int  # samples with at least one violation
    first_violation: Violation | None
    seconds: float = 0.0  # wall-clock time of the check
    plan_ok: bool = True  # the file's own ``ok``
    violating_times: list[float] = field(default_factory=list, repr=False)

    @property
    def ok(self) -> bool:
        return self.first_violation is None

    def first_violation_line(self) -> str:
        return "" if self.first_violation is None else self.first_violation.line()

    def to_json(self) -> dict:
        return {
            "task": self.task,
            "source": self.source,
            "ok": self.ok,
            "clearance_mm": round(self.clearance * 1000, 4),
            "contact_tolerance_mm": round(self.contact_tolerance * 1000, 4),
            "cap_mm": round(self.cap * 1000, 4),
            "rate_hz": self.rate_hz,
            "t_start": round(self.t_start, 4),
            "t_end": round(self.t_end, 4),
            "samples": self.samples,
            "minima": {k: v.to_json() for k, v in self.minima.items()},
            "violating_samples": self.violations,
            "first_violation": None
            if self.first_violation is None
            else self.first_violation.to_json(),
            "seconds": round(self.seconds, 3),
            "plan_ok": self.plan_ok,
        }

    def summary_lines(self) -> list[str]:
        rate = "the file's samples" if self.rate_hz is None else f"{self.rate_hz:g} Hz"
        out = [
            f"clearance of {self.task} ({self.source}): {self.samples} samples "
            f"({rate}, t = {self.t_start:.3f} .. {self.t_end:.3f} s) in {self.seconds:.2f} s; "
            f"every pair not in contact by design keeps more than {self.clearance * 1000:.1f} mm"
        ]
        for kind in CLASSES:
            m = self.minima[kind]
            if m.measured:
                out.append(
                    f"  {kind:16s} min {m.distance * 1000:8.2f} mm at t={m.t:.3f} s "
                    f"({m.body_a} / {m.body_b})"
                )
            else:
                out.append(f"  {kind:16s} nothing within {self.cap * 1000:.0f} mm")
        if not self.plan_ok:
            out.append("  (the timed plan is incomplete: 'ok' is false; its samples are checked)")
        if self.ok:
            out.append("clear")
        else:
            out.append(
                f"VIOLATED at {self.violations} sample(s); first: {self.first_violation_line()}"
            )
        return out


# --------------------------------------------------------------------------------------------
# Where the blocks are.
