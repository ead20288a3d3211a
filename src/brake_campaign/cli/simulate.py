"""``brake-campaign simulate OUT``: write a simulated campaign folder and its ground truth."""

from __future__ import annotations

import argparse
import sys

from brake_campaign.errors import ConfigError, describe

#: ``--mdf-version`` -> the MDF version the Autobox recordings are written in
MDF_VERSIONS = {"4": "4.10", "3": "3.30"}

HELP = """Simulate a campaign of ABS full brakings and write it below OUT exactly as the test
track delivers one (OUT/<campaign_id>/: campaign.toml, runsheet.csv, weather.csv, the DBC, the
rim transfer function and runs/<run_id>/{autobox.mf4 (or .mdf), rim.csv, can.asc}), with the
ground truth beside it in OUT/_truth/<campaign_id>/ (runs.parquet, signals/<run_id>.parquet), where
the pipeline does not look. The same seed gives byte-identical files. The sensors are simulated
as they are (a light barrier's analog front end, a Correvit's latency, coloured noise and height
dependence, the reflectors' tape, CAN latency, a rim's front end); --ideal-sensors simulates
them as the estimators assume them."""

EXIT_STATUS = {
    0: "the campaign and its truth written",
    2: "an invalid option (unknown strategy, --runs below 1, a sensors file that cannot be "
       "read or holds an unknown key) or a campaign of the same id exists (use --overwrite)",
}


def _strategies(text: str) -> tuple[str, ...]:
    names = tuple(s.strip() for s in text.split(",") if s.strip())
    if not names:
        raise argparse.ArgumentTypeError("give at least one strategy, e.g. hard,soft,wlc")
    return names


def _share(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"a share lies in [0, 1], found {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out", metavar="OUT", help="folder that receives the campaign and _truth/")
    parser.add_argument("--runs", type=int, required=True, metavar="N", help="number of runs")
    parser.add_argument("--strategies", type=_strategies, default=("hard", "soft", "wlc"),
                        metavar="LIST",
                        help="comma-separated damper strategies, the first is the baseline "
                             "(default: hard,soft,wlc)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of every draw (default: 0)")
    parser.add_argument("--road", default="dry", metavar="dry|wet",
                        help="road condition, or one per day comma-separated (default: dry)")
    parser.add_argument("--days", type=int, default=1, metavar="D",
                        help="test days the runs are spread over (default: 1)")
    parser.add_argument("--spread", type=float, default=1.0, metavar="X",
                        help="factor on every nuisance scatter and drift (default: 1; 0 holds "
                             "everything but the strategy constant)")
    parser.add_argument("--bad-share", type=_share, default=0.0, metavar="F",
                        help="share of runs spoiled on purpose (truncated MDF4, garbage rim "
                             "CSV, missing reflector, unknown strategy, valid = 0, hostile "
                             "remark; default: 0)")
    parser.add_argument("--violation-share", type=_share, default=0.05, metavar="F",
                        help="share of runs with a held-constant value outside its window "
                             "(default: 0.05)")
    parser.add_argument("--order", choices=("interleaved", "blocked"), default="interleaved",
                        help="strategy order: randomised blocks, or one strategy after the "
                             "other each day (default: interleaved)")
    parser.add_argument("--campaign-id", default=None, metavar="ID",
                        help="campaign id (default: <first day>_griesheim-sim<seed>)")
    parser.add_argument("--no-frf", action="store_true",
                        help="do not write transfer/rim_fz_frf.csv")
    parser.add_argument("--mdf-version", choices=("4", "3"), default="4",
                        help="Autobox recordings as MDF 4.10 (autobox.mf4, the default) or as "
                             "MDF 3.30 archives of older ControlDesk versions (autobox.mdf)")
    parser.add_argument("--ideal-sensors", action="store_true",
                        help="sensors as the estimators assume them (a logistic light-barrier "
                             "edge, a Correvit of white noise without latency or height "
                             "dependence, exactly 5.000 m between the reflectors, CAN frames "
                             "on time); default: the sensors as they are")
    parser.add_argument("--gear", choices=("N", "3", "2"), default="N",
                        help="the gear the runs brake in: in gear the engine's inertia acts on "
                             "the front wheels until the driver opens the clutch, around the "
                             "brake onset (default: N)")
    parser.add_argument("--tire", choices=("magic-formula", "burckhardt"),
                        default="magic-formula",
                        help="the tire's steady curve: a published Magic Formula set (the "
                             "default) or Burckhardt's, the curve the processing fits")
    parser.add_argument("--tire-transient", choices=("carcass", "relaxation"),
                        default="carcass",
                        help="the tire's transient: the carcass's force dynamics (the default) "
                             "or the first-order relaxation the lag fit assumes")
    parser.add_argument("--vbox", choices=("vbo", "vbb"), default=None,
                        help="every run also gets a Racelogic VBOX file (vbox.vbo, its text "
                             "export, or vbox.vbb, its binary file), its trigger input on the "
                             "braking reflector's light barrier")
    parser.add_argument("--vbox-only", action="store_true",
                        help="the VBOX is the runs' only instrument (no Autobox, rim or CAN "
                             "file): a lab that tests with a VBOX alone; needs --vbox")
    parser.add_argument("--sensors", default=None, metavar="FILE",
                        help="TOML file of the realistic sensors' ranges (every field of "
                             "SensorRanges: the light barrier's front end and beam, the "
                             "Correvit's latency, noise and height sensitivity, the tape, CAN "
                             "and rim latencies; unknown keys are refused); default: the "
                             "built-in ranges")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing campaign of the same id")


def run(args: argparse.Namespace) -> int:
    # start-up: +24 ms CPU if at the top (bench_startup.py --lazy-imports)
    from tqdm import tqdm

    # start-up: +1292 ms CPU if at the top (bench_startup.py --lazy-imports)
    from brake_campaign.synthetic.physical.campaign import simulate_campaign

    # start-up: +187 ms CPU if at the top (bench_startup.py --lazy-imports)
    from brake_campaign.synthetic.physical.tire import TireParams

    if args.runs < 1:
        raise ConfigError(describe("--runs must be at least 1", found=str(args.runs)))
    ranges = None
    if args.sensors is not None:
        if args.ideal_sensors:
            raise ConfigError(describe("--sensors sets the realistic sensors; it cannot be "
                                       "combined with --ideal-sensors"))
        # start-up: 1 ms more than simulate_campaign's import above (python -X importtime)
        from brake_campaign.synthetic.physical.sensor_file import load_sensor_ranges

        ranges = load_sensor_ranges(args.sensors)
    roads = tuple(r.strip() for r in args.road.split(","))
    road: str | tuple[str, ...] = roads[0] if len(roads) == 1 else roads
    with tqdm(total=args.runs, unit="run", desc="simulate", file=sys.stderr,
              disable=args.quiet or not sys.stderr.isatty()) as bar:

        def progress(done: int, total: int, run_id: str) -> None:
            bar.set_postfix_str(run_id)
            bar.update(1)

        truth = simulate_campaign(
            args.out, n_runs=args.runs, strategies=args.strategies, seed=args.seed,
            road_condition=road, days=args.days, nuisance_spread=args.spread,
            bad_run_share=args.bad_share, order=args.order, campaign_id=args.campaign_id,
            violation_share=args.violation_share, write_frf=not args.no_frf,
            mdf_version=MDF_VERSIONS[args.mdf_version], ideal_sensors=args.ideal_sensors,
            gear=args.gear, tire=TireParams(curve=args.tire.replace("-", "_"),
                                            transient=args.tire_transient),
            vbox=args.vbox, vbox_only=args.vbox_only,
            sensor_ranges=ranges, overwrite=args.overwrite,
            progress=progress)
    print(f"simulated {args.runs} run(s): campaign {truth.campaign_dir}, "
          f"truth {truth.truth_dir}")
    return 0
