import re

import pandas as pd
import pytest

from brake_campaign.campaign.config import CampaignConfig
from brake_campaign.campaign.runsheet import RUNSHEET_COLUMNS, read_runsheet
from brake_campaign.errors import CampaignLayoutError, InputFileError
from brake_campaign.synthetic.writers.campaign_files import write_runsheet

CONFIG = CampaignConfig.model_validate({
    "campaign_id": "c1", "site": "s", "vehicle": "v", "track_heading_deg": 72.0,
    "nominal_speed_kmh": 100.0, "reflector_gap_m": 5.0, "baseline_strategy": "hard",
    "can_time_offset_s": 0.0,
    "strategies": {"hard": {"description": "h"}, "soft": {"description": "s"},
                   "wlc": {"description": "w"}},
})
HEADER = ",".join(RUNSHEET_COLUMNS)
GOOD = "2026-06-03T09:14:02Z,hard,Max,N,2.30,35.5,dry,asphalt,28.5,0.1,1,"


def sheet(tmp_path, *rows, header=HEADER, name="runsheet.csv"):
    path = tmp_path / name
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


def row(run_id="r01", **changes):
    cells = dict(zip(RUNSHEET_COLUMNS[1:], GOOD.split(","), strict=True))
    cells.update(changes)
    return ",".join([run_id, *cells.values()])


def test_reads_typed_columns(tmp_path):
    rs = read_runsheet(sheet(tmp_path, row("r01"),
                             row("r02", start_utc="2026-06-03T11:20:00.5+02:00", valid="0",
                                 strategy="soft", road_condition="wet", road_type="concrete",
                                 pavement_temp_degc="")),
                       CONFIG)
    t = rs.table
    assert rs.problems == {}
    assert list(t.columns) == list(RUNSHEET_COLUMNS)
    assert rs.run_ids == ["r01", "r02"]
    assert str(t["start_utc"].dtype) == "datetime64[us, UTC]"
    assert t["start_utc"].iloc[1] == pd.Timestamp("2026-06-03T09:20:00.5", tz="UTC")
    assert t["valid"].tolist() == [True, False]
    assert t["tire_pressure_bar"].dtype == "float64" and t["tire_pressure_bar"].iloc[0] == 2.30
    assert pd.isna(t["pavement_temp_degc"].iloc[1])  # empty numeric cell: not recorded
    assert t["gear"].tolist() == ["N", "N"] and t["driver"].iloc[0] == "Max"
    assert rs.clean().equals(t)


def test_remarks_are_kept_verbatim(tmp_path):
    remarks = ['"a, b, ""quoted"" and\na line break"', '" <script>alert(1)</script> "',
               '"ü\r\nCRLF"']
    path = tmp_path / "runsheet.csv"
    rows = [row(f"r0{i}").rsplit(",", 1)[0] + "," + r for i, r in enumerate(remarks)]
    path.write_bytes(("\n".join([HEADER, *rows]) + "\n").encode())
    rs = read_runsheet(path, CONFIG)
    assert rs.problems == {}
    assert rs.table["remarks"].tolist() == ['a, b, "quoted" and\na line break',
                                            " <script>alert(1)</script> ", "ü\r\nCRLF"]


def test_lines_are_counted_across_quoted_line_breaks(tmp_path):
    first = row("r01").rsplit(",", 1)[0] + ',"one\ntwo\nthree"'
    rs = read_runsheet(sheet(tmp_path, first, row("r02", valid="x")), CONFIG)
    assert rs.problems["r02"] == [f"{tmp_path / 'runsheet.csv'} (run r02): line 5, column "
                                  "valid: expected 1 or 0, found 'x'"]


def test_utf8_bom_and_blank_lines_are_accepted(tmp_path):
    path = tmp_path / "runsheet.csv"
    path.write_bytes(("\ufeff" + HEADER + "\n" + row("r01") + "\n\n").encode("utf-8"))
    assert read_runsheet(path, CONFIG).run_ids == ["r01"]


def test_columns_may_come_in_any_order(tmp_path):
    cols = list(RUNSHEET_COLUMNS)
    cells = row("r01").split(",")
    order = list(reversed(range(len(cols))))
    path = sheet(tmp_path, ",".join(cells[i] for i in order),
                 header=",".join(cols[i] for i in order))
    rs = read_runsheet(path, CONFIG)
    assert rs.table["strategy"].tolist() == ["hard"] and list(rs.table.columns) == cols


# ---- fatal for the whole sheet


def test_missing_columns_are_named(tmp_path):
    path = sheet(tmp_path, header=HEADER.replace(",slope_pct", "").replace(",driver", ""))
    with pytest.raises(InputFileError, match=r"runsheet\.csv: bad header: missing columns "
                                             r"\['driver', 'slope_pct'\]"):
        read_runsheet(path, CONFIG)


def test_unknown_column_gets_a_hint(tmp_path):
    path = sheet(tmp_path, row(), header=HEADER.replace("tire_pressure_bar", "tyre_pressure_bar"))
    with pytest.raises(InputFileError, match=r"missing columns \['tire_pressure_bar'\]; unknown "
                                             r"column 'tyre_pressure_bar'; did you mean "
                                             r"'tire_pressure_bar'\?"):
        read_runsheet(path, CONFIG)


def test_extra_and_repeated_columns_are_errors(tmp_path):
    with pytest.raises(InputFileError, match=r"unknown column 'operator'"):
        read_runsheet(sheet(tmp_path, header=HEADER + ",operator"), CONFIG)
    with pytest.raises(InputFileError, match=r"columns \['gear'\] appear more than once"):
        read_runsheet(sheet(tmp_path, header=HEADER + ",gear"), CONFIG)


def test_empty_file_header_only_and_missing_file(tmp_path):
    empty = tmp_path / "runsheet.csv"
    empty.write_bytes(b"")
    with pytest.raises(InputFileError, match=r"runsheet\.csv: empty file"):
        read_runsheet(empty, CONFIG)
    with pytest.raises(InputFileError, match=r"the run sheet lists no runs"):
        read_runsheet(sheet(tmp_path), CONFIG)
    with pytest.raises(InputFileError, match=r"nope\.csv: cannot read file"):
        read_runsheet(tmp_path / "nope.csv", CONFIG)


def test_broken_quoting_is_fatal(tmp_path):
    path = sheet(tmp_path, row("r01"), row("r02").rsplit(",", 1)[0] + ',"never closed',
                 row("r03"))
    with pytest.raises(InputFileError, match=r"broken CSV quoting"):
        read_runsheet(path, CONFIG)


def test_not_utf8_names_the_line(tmp_path):
    path = tmp_path / "runsheet.csv"
    path.write_bytes((HEADER + "\n" + row("r01") + "\n").encode() + "r02,Müller".encode("latin-1"))
    with pytest.raises(InputFileError, match=r"line 3 is not UTF-8 text"):
        read_runsheet(path, CONFIG)


# ---- problems of single runs: the others go on


def test_unknown_strategy_fails_only_that_run(tmp_path):
    rs = read_runsheet(sheet(tmp_path, row("r01"), row("r02", strategy="sotf"), row("r03")),
                       CONFIG)
    assert rs.run_ids == ["r01", "r02", "r03"]
    assert list(rs.problems) == ["r02"]
    (msg,) = rs.problems["r02"]
    assert "(run r02): line 3, column strategy: strategy not defined in campaign.toml" in msg
    assert "found 'sotf'; did you mean 'soft'?" in msg
    assert rs.clean()["run_id"].tolist() == ["r01", "r03"]


def test_without_a_config_the_strategy_is_not_checked(tmp_path):
    assert read_runsheet(sheet(tmp_path, row("r01", strategy="anything")), None).problems == {}


def test_duplicate_run_id_flags_the_run_and_keeps_the_first_row(tmp_path):
    rs = read_runsheet(sheet(tmp_path, row("r01", driver="A"), row("r02"),
                             row("r01", driver="B")), CONFIG)
    assert rs.run_ids == ["r01", "r02"]
    assert rs.table["driver"].iloc[0] == "A"
    assert rs.problems == {"r01": [f"{tmp_path / 'runsheet.csv'} (run r01): line 4: run id "
                                   "already used on line 2"]}


@pytest.mark.parametrize("bad", ["../r01", "r/01", "r 01", "_r01", "r..1", "x" * 65])
def test_invalid_run_id_is_left_out_of_the_table(tmp_path, bad):
    rs = read_runsheet(sheet(tmp_path, row("r01"), row(bad)), CONFIG)
    assert rs.run_ids == ["r01"]
    (msg,) = rs.problems[bad]
    assert "line 3, column run_id: not a valid run id" in msg


def test_empty_run_id_is_keyed_by_its_line(tmp_path):
    rs = read_runsheet(sheet(tmp_path, row("r01"), row("")), CONFIG)
    assert "line 3, column run_id: not a valid run id: is empty" in rs.problems["line 3"][0]


@pytest.mark.parametrize(("column", "value", "pattern"), [
    ("start_utc", "03.06.2026 09:14", r"column start_utc: not an ISO 8601 time, found "
                                      r"'03\.06\.2026 09:14'"),
    ("start_utc", "", r"column start_utc: is empty"),
    ("tire_pressure_bar", "2,3", None),  # unquoted decimal comma: a field too many
    ("tire_pressure_bar", "2.3 bar", r"column tire_pressure_bar: is not a number, found "
                                     r"'2\.3 bar'"),
    ("slope_pct", "inf", r"column slope_pct: is not a finite number"),
    # accepted: a road steeper than a wall, a tire at 230 "bar" (psi)
    ("slope_pct", "1e300", r"column slope_pct: expected a value in \[-50, 50\], found '1e300'"),
    ("tire_pressure_bar", "33", r"column tire_pressure_bar: expected a value in \[0, 10\]"),
    ("pavement_temp_degc", "-300", r"column pavement_temp_degc: expected a value in"),
    ("valid", "yes", r"column valid: expected 1 or 0, found 'yes'"),
    ("valid", "", r"column valid: is empty"),
    ("road_condition", "damp", r"column road_condition: expected one of \['dry', 'wet'\], "
                               r"found 'damp'"),
    ("road_type", "Asphalt", r"column road_type: expected one of \['asphalt', 'concrete', "
                             r"'cobblestone'\], found 'Asphalt'; did you mean 'asphalt'\?"),
    ("strategy", "", r"column strategy: is empty"),
])
def test_bad_values_name_line_and_column(tmp_path, column, value, pattern):
    rs = read_runsheet(sheet(tmp_path, row("r01"), row("r02", **{column: value})), CONFIG)
    assert list(rs.problems) == ["r02"]
    msg = " | ".join(rs.problems["r02"])
    assert "runsheet.csv (run r02): line 3" in msg
    if pattern is None:
        assert "line 3 has 14 fields, expected 13" in msg
    else:
        assert re.search(pattern, msg), msg
    assert rs.run_ids == ["r01", "r02"]  # the run stays listed, quarantined


def test_unreadable_values_become_missing_not_defaults(tmp_path):
    rs = read_runsheet(sheet(tmp_path, row("r01", valid="2", tire_pressure_bar="x",
                                           start_utc="soon")), CONFIG)
    t = rs.table
    assert pd.isna(t["valid"].iloc[0]) and pd.isna(t["tire_pressure_bar"].iloc[0])
    assert pd.isna(t["start_utc"].iloc[0])
    assert len(rs.problems["r01"]) == 3


def test_written_runsheet_reads_back_equal(tmp_path):
    rows = pd.DataFrame({
        "run_id": ["r01", "r02", "r03"],
        "start_utc": pd.to_datetime(["2026-06-03T09:14:02.125Z", "2026-06-03T09:20:00Z",
                                     "2026-06-03T09:31:10.000001Z"], utc=True,
                                   format="ISO8601").as_unit("us"),  # as read; pandas 2: ns
        "strategy": ["hard", "soft", "wlc"],
        "driver": ["Max", "Erika Müller", ""],
        "gear": ["N", "N", "N"],
        "tire_pressure_bar": [2.3, 0.1 + 0.2, float("nan")],
        "tire_temp_degc": [35.5, 36.0, 1e-05],
        "road_condition": ["dry", "wet", "dry"],
        "road_type": ["asphalt", "concrete", "cobblestone"],
        "pavement_temp_degc": [28.5, 29.0, -3.25],
        "slope_pct": [0.1, -0.1, 0.0],
        "valid": [True, False, True],
        "remarks": ["", 'comma, "quote"\nand <b>html</b>', " spaced "],
    })
    path = tmp_path / "runsheet.csv"
    write_runsheet(path, rows[list(reversed(rows.columns))])
    rs = read_runsheet(path, CONFIG)
    assert rs.problems == {}
    expected = rows.astype({c: "string" for c in rows.columns if rows[c].dtype == object}
                           ).astype({"valid": "boolean"})
    pd.testing.assert_frame_equal(rs.table, expected, check_dtype=False)
    assert path.read_text(encoding="utf-8").splitlines()[1].startswith(
        "r01,2026-06-03T09:14:02.125Z,hard,Max,N,2.3,35.5,dry,asphalt,28.5,0.1,1,")


def test_writer_refuses_rows_that_break_the_contract(tmp_path):
    rows = pd.DataFrame({c: ["x"] for c in RUNSHEET_COLUMNS})
    with pytest.raises(CampaignLayoutError, match=r"missing columns \['remarks'\]"):
        write_runsheet(tmp_path / "r.csv", rows.drop(columns="remarks"))
    rows["start_utc"] = pd.Timestamp("2026-06-03T09:00")
    rows["valid"] = 1
    with pytest.raises(CampaignLayoutError, match=r"cannot write line 2: .*has no time zone"):
        write_runsheet(tmp_path / "r.csv", rows)
    assert not (tmp_path / "r.csv").exists()


def test_a_remark_longer_than_the_csv_modules_field_limit_is_read(tmp_path):
    import csv

    remark = "braked late; " * 20_000  # 260,000 characters, twice csv.field_size_limit()
    limit = csv.field_size_limit()
    rs = read_runsheet(sheet(tmp_path, row("r01", remarks=f'"{remark}"'), row("r02")), CONFIG)
    assert rs.problems == {}
    assert rs.table["remarks"].iloc[0] == remark
    assert csv.field_size_limit() == limit  # put back for the rest of the process


def test_an_absurdly_large_field_fails_its_row_not_the_sheet(tmp_path):
    rs = read_runsheet(sheet(tmp_path, row("r01"), row("r02", remarks="x" * 1_000_001),
                             row("r03", driver="y" * 1_500_000)), CONFIG)
    assert rs.run_ids == ["r01", "r02", "r03"]
    assert sorted(rs.problems) == ["r02", "r03"]
    assert re.search(r"runsheet\.csv \(run r02\): line 3, column remarks: a field of "
                     r"1,000,001 characters, more than the 1,000,000 a run sheet cell may "
                     r"hold; the row is not used", rs.problems["r02"][0])
    assert "column driver: a field of 1,500,000 characters" in rs.problems["r03"][0]
    assert len(rs.problems["r03"][0]) < 400  # the field itself is not echoed
    assert rs.clean()["run_id"].tolist() == ["r01"]


def test_the_optional_taped_stop_position_is_read_and_checked(tmp_path):
    from brake_campaign.campaign.runsheet import RUNSHEET_COLUMNS, read_runsheet

    header = ",".join((*RUNSHEET_COLUMNS, "stop_position_m"))
    row = ("{id},2026-06-03T09:00:00Z,hard,A,N,2.3,30,dry,asphalt,25,0.0,1,,{stop}")
    path = tmp_path / "runsheet.csv"
    path.write_text("\n".join([header, row.format(id="r001", stop="41.23"),
                               row.format(id="r002", stop=""),
                               row.format(id="r003", stop="-3")]) + "\n")
    sheet = read_runsheet(path, None)
    stops = sheet.table.set_index("run_id")["stop_position_m"]
    assert stops["r001"] == 41.23 and stops.isna()["r002"]
    assert "r003" in sheet.problems and "cannot be negative" in sheet.problems["r003"][0]
    assert "r001" not in sheet.problems
