"""Experiment results: rows of successes beside the paper's, as JSON, a table and a plot."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


@dataclass
class Row:
    """One cell of a paper's table: a method on an instance under a condition."""

    method: str
    instance: str
    condition: str
    successes: int
    trials: int
    paper_successes: int | None = None
    paper_trials: int | None = None

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")


@dataclass
class ExperimentResult:
    experiment: str
    wall_s: float
    rows: list[Row]
    notes: list[str] = field(default_factory=list)
    trials: list[dict[str, Any]] = field(default_factory=list)
    #: More results by name, kept in the JSON (the augmentation experiments' costs).
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self, with_trials: bool = False) -> dict[str, Any]:
        doc: dict[str, Any] = {
            "experiment": self.experiment,
            "wall_s": round(self.wall_s, 2),
            "rows": [asdict(r) for r in self.rows],
        }
        doc.update(self.extra)
        if self.notes:
            doc["notes"] = self.notes
        if with_trials:
            doc["trials"] = self.trials
        return doc

    def table(self) -> str:
        """Ours beside the paper's, one line per row."""
        head = f"{'method':<11} {'instance':<22} {'condition':<14} {'sim':>8} {'paper':>8}"
        lines = [f"{self.experiment}  ({self.wall_s:.1f} s)", head, "-" * len(head)]
        for r in self.rows:
            paper = "-"
            if r.paper_successes is not None:
                paper = (
                    f"{r.paper_successes}/{r.paper_trials}"
                    if r.paper_trials
                    else f"{r.paper_successes}/?"
                )
            ours = f"{r.successes}/{r.trials}"
            lines.append(f"{r.method:<11} {r.instance:<22} {r.condition:<14} {ours:>8} {paper:>8}")
        lines.extend(f"note: {n}" for n in self.notes)
        return "\n".join(lines)

    def save(self, directory: Path) -> tuple[Path, Path]:
        """Write ``<experiment>.json`` (with per-trial records) and ``<experiment>.png``."""
        directory.mkdir(parents=True, exist_ok=True)
        json_path = directory / f"{self.experiment}.json"
        json_path.write_text(json.dumps(self.to_json(with_trials=True), indent=2) + "\n")
        png_path = directory / f"{self.experiment}.png"
        self._plot(png_path)
        return json_path, png_path

    def _plot(self, path: Path) -> None:
        labels = [f"{r.method}\n{r.instance}\n{r.condition}" for r in self.rows]
        ours = [r.rate * 100 for r in self.rows]
        paper = [
            (r.paper_successes / r.paper_trials * 100)
            if r.paper_successes is not None and r.paper_trials
            else float("nan")
            for r in self.rows
        ]
        fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(self.rows) + 2), 4.0))
        xs = range(len(self.rows))
        ax.bar([x - 0.2 for x in xs], ours, width=0.4, label="sim", color="#3a7ca5")
        ax.bar([x + 0.2 for x in xs], paper, width=0.4, label="paper", color="#c9a227")
        ax.set_xticks(list(xs), labels, fontsize=6)
        ax.set_ylabel("success rate [%]")
        ax.set_ylim(0, 105)
        ax.set_title(self.experiment)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
