"""The outcome of a batch: :class:`BatchResult`, its totals, summary and JSON report."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from wfbridge.atomic import atomic_open
from wfbridge.diagnostics import Code, Location, ObjFileError, make_error
from wfbridge.limits import DEFAULT_LIMITS

from .files import check_report_path, shorten

__all__ = ["BatchResult"]


@dataclass
class BatchResult:
    """Outcomes of a batch, in input order, with totals and the report."""

    job: str
    outcomes: list = field(default_factory=list)
    seconds: float = 0.0
    workers: int = 1
    scheduler: str | None = None
    in_place: bool = False

    @property
    def totals(self) -> dict[str, int]:
        t = {"ok": 0, "failed": 0, "skipped": 0}  # "not run" after an interruption
        for o in self.outcomes:
            t[o["status"]] = t.get(o["status"], 0) + 1
        t["total"] = len(self.outcomes)
        changed = [o["details"].get("changed") for o in self.outcomes
                   if isinstance(o.get("details"), dict) and "changed" in o["details"]]
        if changed or self.in_place:  # in place: which files were rewritten
            t["changed"] = sum(1 for c in changed if c)
            t["unchanged"] = sum(1 for c in changed if not c)
        return t

    @property
    def failed(self) -> list[dict]:
        return [o for o in self.outcomes if o["status"] == "failed"]

    @property
    def exit_code(self) -> int:
        """0 when every file was done or skipped, 1 when any failed or did not run."""
        return 1 if self.failed or self.totals.get("not run") else 0

    def as_dict(self) -> dict:
        return {"job": self.job, "seconds": round(self.seconds, 3), "workers": self.workers,
                "scheduler": self.scheduler, "totals": self.totals, "files": self.outcomes}

    def write_report(self, path: str | os.PathLike) -> None:
        """Write the JSON report atomically (the old report or the complete new one).

        Raises:
            ObjFileError: FILE_UNWRITABLE, the report cannot be written.
        """
        check_report_path(path)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        try:
            with atomic_open(path, "w", encoding="utf-8") as fh:
                json.dump(self.as_dict(), fh, indent=1, default=str)
                fh.write("\n")
        except OSError as exc:
            raise make_error(Code.FILE_UNWRITABLE, f"cannot write the report {path}: "
                             f"{exc.strerror or exc}", Location(str(path)),
                             cls=ObjFileError) from exc

    def summary(self, max_failures: int = 20) -> str:
        """A plain-text summary table (the CLI prints it)."""
        t = self.totals
        rows = [f"{self.job}: {t['total']} file(s) in {self.seconds:.1f} s "
                f"with {self.workers} worker(s)",
                f"  {'ok':<8}{t['ok']:>7}", f"  {'failed':<8}{t['failed']:>7}",
                f"  {'skipped':<8}{t['skipped']:>7}"]
        if "changed" in t:
            rows += [f"  {'changed':<10}{t['changed']:>5}  (rewritten, the original kept)",
                     f"  {'unchanged':<10}{t['unchanged']:>5}  (left as they were)"]
        if t.get("not run"):
            rows.append(f"  {'not run':<8}{t['not run']:>7}  (interrupted)")
        fails = self.failed
        if fails:
            rows.append("failed files:")
            w = min(60, max(len(o["input"]) for o in fails[:max_failures]))
            for o in fails[:max_failures]:
                msg = shorten((o["error"] or "").splitlines()[0] if o["error"] else "",
                              DEFAULT_LIMITS.max_message_chars)
                rows.append(f"  {o['input'][-w:]:<{w}}  {msg}")
            if len(fails) > max_failures:
                rows.append(f"  ... and {len(fails) - max_failures} more (see the report)")
        return "\n".join(rows)
