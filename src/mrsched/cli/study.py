"""``mrsched study``: analyse, simulate, export and administer the user study (docs/design.md §8)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from mrsched.errors import InputError

study_app = typer.Typer(help="The user study: analyze, simulate, export, admin.", no_args_is_help=True)
admin_app = typer.Typer(help="Create and list participants directly in a study database.",
                        no_args_is_help=True)
study_app.add_typer(admin_app, name="admin")


def _existing_db(db: Path) -> Path:
    if db.is_dir():
        raise InputError("is a directory, not a study database", where=str(db))
    if not db.is_file():
        raise InputError("no such study database", where=str(db))
    return db


def _writable_db(db: Path) -> None:
    """A database we may fill: a study database or a new file in an existing directory (checked before work)."""
    from mrsched.study.storage import StudyStore

    if db.exists() and not db.is_file():
        raise InputError("is a directory, not a study database", where=str(db))
    if not db.parent.is_dir():
        raise InputError("directory does not exist", where=str(db.parent))
    StudyStore(db).close()


@study_app.command("analyze")
def analyze_cmd(
    db: Path = typer.Argument(..., help="Study database (SQLite)."),
    out: Path = typer.Option(..., "--out", help="Directory for stats.md, stats.json and the figures."),
    fmt: str = typer.Option("table", "--format", help="table or json (summary on stdout)."),
) -> None:
    """Totals per case, ANOVAs, paired t-tests (both times, distance), questionnaires, measures, figures."""
    from mrsched.study.analysis import analyze

    if fmt not in ("table", "json"):
        raise InputError(f"must be table or json, got {fmt!r}", where="--format")
    stats = analyze(_existing_db(db), out)
    if fmt == "json":
        typer.echo(json.dumps({k: v for k, v in stats.items() if k != "totals"}, indent=2))
        return
    from rich.console import Console

    c = Console()
    c.print(f"[bold]{stats['participants']}[/] participants; wrote {out}/stats.md, stats.json, figures")
    ow, rm = stats["one_way_anova_reward"], stats["rm_anova_reward"]
    if "error" not in ow:
        c.print(f"reward, one-way ANOVA: F = {ow['F']:.3f}, p = {ow['p']:.4f}")
    if "error" not in rm:
        c.print(f"reward, repeated-measures ANOVA: F = {rm['F']:.3f}, p = {rm['p']:.4f}")
    names = {"own_time": "own time", "both_time": "time until both arrived", "distance": "distance"}
    for key in ("paired_t_own_time", "paired_t_both_time", "paired_t_distance"):
        t = stats[key]
        if "error" not in t:
            dz = "n/a" if t["cohens_d_z"] is None else f"{t['cohens_d_z']:.3f}"
            dav = "n/a" if t["cohens_d_av"] is None else f"{t['cohens_d_av']:.3f}"
            pw = "n/a" if t["achieved_power"] is None else f"{t['achieved_power']:.2f}"
            c.print(f"{names[t['measure']]}, case 1 vs 2: t({t['df']}) = {t['t']:.3f}, p = {t['p']:.4f}, "
                    f"d_z = {dz}, d_av = {dav}, achieved power {pw}")


@study_app.command("simulate")
def simulate_cmd(
    db: Path = typer.Option(..., "--db", help="Study database to fill (created if missing)."),
    participants: int = typer.Option(8, help="Number of scripted participants."),
    seed: int = typer.Option(0, help="Seed of the rewards and of the bots' choices."),
    pace: float = typer.Option(400.0, help="Robot pace in cells/s for the bots' sessions."),
    order: str = typer.Option("full", help="Case order: full, latin or a permutation like 2,1,3."),
    strategies: str = typer.Option("greedy,epsilon,thompson", help="Bot strategies, assigned in turn."),
    study_config: Path | None = typer.Option(None, "--study-config", help="JSON/TOML study config."),
    think: str = typer.Option("0,0", "--think", help="Bots' decision time per trial, uniform MIN,MAX seconds."),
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
    try:
        lo, hi = (float(x) for x in think.split(","))
    except ValueError:
        raise InputError(f"must be MIN,MAX seconds, got {think!r}", where="--think") from None
    if not 0 <= lo <= hi <= 60:
        raise InputError(f"must be 0 <= MIN <= MAX <= 60 seconds, got {think!r}", where="--think")
    _writable_db(db)
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]scripted participants"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=Console(stderr=True)) as bar:
        job = bar.add_task("bots", total=participants)
        res = simulate_study(db, participants, seed=seed, pace=pace, config=cfg, order=order, strategies=strat,
                             think=(lo, hi), progress=lambda done, total: bar.update(job, completed=done))
    typer.echo(f"simulated {len(res)} participants x {len(res[0]['sessions'])} sessions into {db}")


@study_app.command("export")
def export_cmd(
    db: Path = typer.Argument(..., help="Study database."),
    out: Path = typer.Option(..., "--out", help="Directory for the CSVs and codebook.md."),
) -> None:
    """Tidy long-format CSVs (one row per trial, per questionnaire item, ...) and a codebook."""
    from mrsched.study.export import export

    counts = export(_existing_db(db), out)
    typer.echo(f"wrote {out}/codebook.md and " + ", ".join(f"{k} ({v} rows)" for k, v in counts.items()))


@study_app.command("power")
def power_cmd(
    d: float = typer.Option(..., "--d", help="Expected effect size, Cohen's d_z of the paired difference."),
    alpha: float = typer.Option(0.05, "--alpha", help="Two-sided significance level."),
    power: float = typer.Option(0.8, "--power", help="Wanted power."),
    fmt: str = typer.Option("table", "--format", help="table or json."),
) -> None:
    """Participants a within-subject (paired) comparison needs, via statsmodels."""
    from mrsched.study.inference import participants_needed

    if fmt not in ("table", "json"):
        raise InputError(f"must be table or json, got {fmt!r}", where="--format")
    r = participants_needed(d, alpha, power)
    if fmt == "json":
        typer.echo(json.dumps(r, indent=2))
        return
    typer.echo(f"paired t-test, two-sided, d_z = {d:g}, alpha = {alpha:g}, power = {power:g}: "
               f"{r['participants']} participants (n = {r['n_exact']:.2f}; achieved power "
               f"{r['achieved_power']:.3f}); {r['participants_balanced']} for a full 6-order counterbalance")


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
    from mrsched.study.config import StudyConfig, config_from_dict
    from mrsched.study.design import parse_order

    parse_order(order, 0)  # validate before the database is touched
    _writable_db(db)
    store = StudyStore(db)
    try:
        saved = store.get_meta("config")  # the server's config, if it ever ran on this database
        cfg = config_from_dict(saved, f"{db}: stored config") if saved else StudyConfig()
        for i in range(count):
            lab = label if count == 1 or label is None else f"{label}{i + 1}"
            p = store.create_participant(lab, order, pace, config=cfg)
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
