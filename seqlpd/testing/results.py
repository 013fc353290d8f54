"""The outcome of one conformance check, and the helper that runs a check safely."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from seqlpd.errors import SeqlpdError

logger = logging.getLogger(__name__)

Status = Literal["pass", "fail", "info", "skip"]


@dataclass(frozen=True)
class CheckResult:
    """One conformance check: ``status`` is pass, fail, info (measured, not judged) or skip."""

    component: str
    check: str
    status: Status
    message: str
    value: float | None = None

    @property
    def passed(self) -> bool:
        """False only for a failed check; info and skip do not fail a component."""
        return self.status != "fail"

    def to_dict(self) -> dict[str, object]:
        """A JSON-friendly view."""
        return {"component": self.component, "check": self.check, "status": self.status,
                "message": self.message, "value": self.value}


#: What a check function returns: ``(status, message, measured value or None)``.
Outcome = tuple[Status, str, float | None]


def run_check(component: str, check: str, fn: Callable[[], Outcome]) -> CheckResult:
    """Run ``fn`` (returning ``(status, message[, value])``); an exception becomes a failure."""
    try:
        out = fn()
    except AssertionError as exc:
        return CheckResult(component, check, "fail", str(exc) or "assertion failed")
    except SeqlpdError as exc:
        return CheckResult(component, check, "fail", f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # any crash of the component is a conformance failure
        logger.debug("check %s of %s crashed", check, component, exc_info=True)
        return CheckResult(component, check, "fail", f"crashed with {type(exc).__name__}: {exc}")
    return CheckResult(component, check, out[0], out[1], out[2])


def failures(results: list[CheckResult]) -> list[CheckResult]:
    """The failed checks."""
    return [r for r in results if not r.passed]


def format_results(results: list[CheckResult]) -> str:
    """Plain-text table of results, one per line (used in assertion messages)."""
    return "\n".join(f"[{r.status.upper():4}] {r.component} {r.check}: {r.message}"
                     for r in results)
