"""``mrsched study``: analyse, simulate, export and administer the user study (docs/design.md §8)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

from mrsched.errors import InputError

study_app = typer.Typer(help="The user study: analyze, simulate, export, admin.", no_args_is_help=True)
admin_app = typer.Typer(help="Create and list participants directly in a study database.",
                        no_args_is_help=True)
study_app.add_typer(admin_app, name="admin")


def _existing_db(db: Path) -> Path:
    if not db.is_file():
        raise InputError("no such study database", where=str(db))
    return db


@study_app.command("analyze")
def analyze_cmd(
    db: Path = typer.Argument(..., help="Study database (SQLite)."),
    out: Path = typer.Option(..., "--out", help="Directory for stats.md, stats.json and the figures."),
    fmt: str = typer.Option("table", "--format", help="table or json (summary on stdout)."),
) -> None:
    """Totals per participant and case, ANOVAs on reward, paired t-tests on time and distance, Figs 7-9."""
    from mrsched.study.analysis import analyze

    if fmt not in ("table", "json"):
        raise InputError(f"must be table or json, got {fmt!r}", where="--format")
    stats = analyze(_existing_db(db), out)
    if fmt == "json":
        typer.echo(json.dumps({k: v for k, v in stats.items() if k != "totals"}, indent=2))
        return
    from rich.console import Console

    c = Console()
    c.print(f"[bold]{stats['participants']}[/] participants; wrote {out}/stats.md, stats.json, fig7-9")
    ow, rm = stats["one_way_anova_reward"], stats["rm_anova_reward"]
    if "error" not in ow:
        c.print(f"reward, one-way ANOVA: F = {ow['F']:.3f}, p = {ow['p']:.4f}")
    if "error" not in rm:
        c.print(f"reward, repeated-measures ANOVA: F = {rm['F']:.3f}, p = {rm['p']:.4f}")
    for key in ("paired_t_time", "paired_t_distance"):
        t = stats[key]
        if "error" not in t:
            dz = "n/a" if t["cohens_d_z"] is None else f"{t['cohens_d_z']:.3f}"
            dav = "n/a" if t["cohens_d_av"] is None else f"{t['cohens_d_av']:.3f}"
            c.print(f"{t['measure']}, case 1 vs 2: t({t['df']}) = {t['t']:.3f}, p = {t['p']:.4f}, "
                    f"d_z = {dz}, d_av = {dav}")


@study_app.command("simulate")
def simulate_cmd(
    db: Path = typer.Option(..., "--db", help="Study database to fill (created if missing)."),
    participants: int = typer.Option(8, help="Number of scripted participants."),
    seed: int = typer.Option(0, help="Seed of the rewards and of the bots' choices."),
    pace: float = typer.Option(400.0, help="Robot pace in cells/s for the bots' sessions."),
    order: str = typer.Option("full", help="Case order: full, latin or a permutation like 2,1,3."),
    strategies: str = typer.Option("greedy,epsilon,thompson", help="Bot strategies, assigned in turn."),
    study_config: Path | None = typer.Option(None, "--study-config", help="JSON/TOML study config."),
) -> None:
    """Fill a study with bots playing through the rosbridge protocol against an in-process server."""
    from mrsched.study.bots import STRATEGIES, simulate_study
    from mrsched.study.config import StudyConfig, load_config
    from mrsched.study.storage import parse_order

    parse_order(order, 0)  # validate before anything is created
    cfg = load_config(study_config) if study_config else StudyConfig()
    strat = [s.strip() for s in strategies.split(",") if s.strip()]
    if not strat:
        raise InputError("needs at least one strategy", where="--strategies")
    bad = [x for x in strat if x not in STRATEGIES]
    if bad:
        raise InputError(f"unknown strategy {bad[0]!r}; choose from {', '.join(STRATEGIES)}", where="--strategies")
    if not 1 <= participants <= 500:
        raise InputError(f"must be an integer in [1, 500], got {participants}", where="--participants")
    if not (0 < pace <= 1000):
        raise InputError(f"must be in (0, 1000] cells/s, got {pace}", where="--pace")
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]scripted participants"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=Console(stderr=True)) as bar:
        job = bar.add_task("bots", total=participants)
        res = simulate_study(db, participants, seed=seed, pace=pace, config=cfg, order=order, strategies=strat,
                             progress=lambda done, total: bar.update(job, completed=done))
    typer.echo(f"simulated {len(res)} participants x {len(res[0]['sessions'])} sessions into {db}")


@study_app.command("export")
def export_cmd(
    db: Path = typer.Argument(..., help="Study database."),
    out: Path = typer.Option(Path("-"), "--out", help="CSV file ('-' for stdout)."),
) -> None:
    """All trials as CSV, one row per trial."""
    from mrsched.study.storage import StudyStore

    store = StudyStore(_existing_db(db))
    try:
        text = store.export_csv()
    finally:
        store.close()
    if str(out) == "-":
        sys.stdout.write(text)
    else:
        try:
            out.write_text(text)
        except OSError as e:
            raise InputError(f"cannot write: {e.strerror}", where=str(out)) from None


@admin_app.command("create")
def admin_create_cmd(
    db: Path = typer.Option(..., "--db", help="Study database (created if missing)."),
    label: str | None = typer.Option(None, help="Participant label (default P<n>)."),
    order: str = typer.Option("full", help="Case order: full, latin or a permutation like 2,1,3."),
    count: int = typer.Option(1, help="How many participants to create."),
    pace: float | None = typer.Option(None, help="Robot pace for their sessions (default: server's)."),
) -> None:
    """Create participants (one session per case); prints each key and the page path to hand out."""
    from mrsched.study.storage import StudyStore

    if count < 1:
        raise InputError(f"must be >= 1, got {count}", where="--count")
    store = StudyStore(db)
    try:
        for i in range(count):
            lab = label if count == 1 or label is None else f"{label}{i + 1}"
            p = store.create_participant(lab, order, pace)
            cases = ",".join(map(str, p["case_order"]))
            typer.echo(f"{p['label']}\tcases {cases}\tkey {p['key']}\t/study.html?key={p['key']}")
    finally:
        store.close()


@admin_app.command("list")
def admin_list_cmd(db: Path = typer.Option(..., "--db", help="Study database.")) -> None:
    """Participants, their case order and progress."""
    from mrsched.study.storage import StudyStore

    store = StudyStore(_existing_db(db))
    try:
        for p in store.participants():
            prog = " ".join(f"c{s['case']}:{s['trials_done']}" for s in p["sessions"])
            typer.echo(f"{p['label']}\tkey {p['key']}\t{prog}")
    finally:
        store.close()


def register(app: typer.Typer) -> None:
    app.add_typer(study_app, name="study")
