"""The configuration inside the bag (issue 24 §2): the MCAP metadata record ``roller_twin`` of
every bag the project writes, read back with an independent reader (the mcap library), and
complete enough to re-run: a loop run from its bag's recorded parameters, and
``replay --params-from-bag`` from a replay's output, give the same estimates bit for bit."""
from __future__ import annotations

import shutil

import pytest
import yaml

from roller_twin import __version__
from roller_twin.bag.import_csv import CsvImportConfig, import_csv
from roller_twin.bag.metadata import nodes_from_yaml, read_bag_metadata
from roller_twin.bag.recover import recover_bag
from roller_twin.bag.writer import BagWriter
from roller_twin.cli.main import main
from roller_twin.loop import BagSink, Collector, LoopConfig, run_loop
from roller_twin.report.run_report import compare_estimates

REPO = __import__("pathlib").Path(__file__).resolve().parents[1]


def mcap_records(bag):
    """{name: metadata map} as the mcap library reads the bag's file (independent of our reader)."""
    from mcap.reader import make_reader
    with open(next(bag.glob("*.mcap")), "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


def test_a_loop_bag_reruns_from_its_recorded_parameters(tmp_path):
    cfg = LoopConfig.from_files(None, "ks_steps", duration=3.0,
                                overrides={"controller": {"strategy": "resonance_tracking"}})
    first = Collector()
    with BagSink(tmp_path / "run") as sink:
        run_loop(cfg, on_message=[first, sink])
    record = mcap_records(tmp_path / "run")["roller_twin"]
    assert record["version"] == __version__ and record["made_by"] == "roller_twin loop"
    nodes = nodes_from_yaml(record["parameters"])
    assert nodes["simulator"]["scenario"] == "ks_steps" and nodes["controller"]["strategy"] == "resonance_tracking"
    again = Collector()
    run_loop(LoopConfig.from_sections(nodes["simulator"], nodes["estimator"], nodes["controller"]), on_message=again)
    same, compared, diffs = compare_estimates(first.estimates, again.estimates)
    assert compared == len(first.estimates) > 50 and same == compared, diffs


def test_replay_output_records_estimator_and_input_and_params_from_bag_reruns_it(tmp_path, capsys):
    params = tmp_path / "est.yaml"
    params.write_text("estimator:\n  ros__parameters:\n    window:\n      cycles: 2\n    pooling:\n"
                      "      max_cycles: 1\n")
    bag = REPO / "bags" / "twin_steady"
    out = tmp_path / "out"
    assert main(["replay", str(bag), "-o", str(out), "--copy-input", "--params", str(params),
                 "--csv", str(tmp_path / "a.csv")]) == 0
    record = mcap_records(out)["roller_twin"]
    assert set(record) >= {"version", "parameters", "estimator_parameters", "input"}
    est = nodes_from_yaml(record["estimator_parameters"])["estimator"]
    assert est["window.cycles"] == 2 and est["pooling.max_cycles"] == 1 and est["machine.drum_mass"] == 2638.0
    assert nodes_from_yaml(record["parameters"])["estimator"] == est
    inp = yaml.safe_load(record["input"])
    assert inp["path"] == str(bag) and inp["size"] == (bag / "twin_steady_0.mcap").stat().st_size
    assert inp["first_stamp"] == "2026-01-01T00:00:00.050000000Z" and inp["last_stamp_ns"] == 1_767_225_610 * 10**9
    # re-run the output (it holds the input topics) with the parameters it was made with
    assert main(["replay", str(out), "--params-from-bag", "--csv", str(tmp_path / "b.csv")]) == 0
    assert (tmp_path / "b.csv").read_text() == (tmp_path / "a.csv").read_text()
    assert main(["replay", str(out), "--csv", str(tmp_path / "c.csv")]) == 0       # defaults: other estimates
    assert (tmp_path / "c.csv").read_text() != (tmp_path / "a.csv").read_text()
    capsys.readouterr()
    assert main(["replay", str(bag), "--params-from-bag"]) == 1                    # made before the record
    err = capsys.readouterr().err
    assert "carries no roller_twin metadata record" in err and len(err.splitlines()) == 1


def test_recover_keeps_the_record_of_an_unfinished_recording(tmp_path):
    w = BagWriter(tmp_path / "rec.partial", file_name="rec_0.mcap")
    w.metadata.parameters = "simulator:\n  ros__parameters:\n    sample_rate: 2000.0\n"
    w.metadata.made_by = "a recorder"
    w.write_metadata()
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for k in range(100):
        w.write("/clock", k * 10**6, b"\x00\x01\x00\x00" + k.to_bytes(4, "little") + bytes(4))
    w.flush()                                   # then killed: no summary, no footer, no metadata.yaml
    shutil.copytree(tmp_path / "rec.partial", tmp_path / "killed.partial")
    w.close()
    recover_bag(tmp_path / "killed")
    md = read_bag_metadata(tmp_path / "killed")
    assert md.made_by == "a recorder" and md.nodes() == {"simulator": {"sample_rate": 2000.0}}
    assert md.other == {"recovered_by": "roller-twin recover"}


def test_imported_csv_bag_records_the_import_settings(tmp_path):
    cfg = CsvImportConfig(time_col="time_ms", time_unit="ms", drum_col="drum_g", frame_col="frame_g",
                          acc_unit="g", gravity="included", angle_col="eccentric_deg", angle_unit="deg")
    import_csv(REPO / "bags" / "daq_export.csv", tmp_path / "daq", cfg)
    md = read_bag_metadata(tmp_path / "daq")
    settings = md.nodes()["import_csv"]
    assert settings["acc_unit"] == "g" and settings["angle_unit"] == "deg" and settings["sample_rate"] == 2000.0
    assert md.made_by == "roller-twin import-csv" and yaml.safe_load(md.input)["size"] > 100_000


def test_every_writer_bag_has_the_record(tmp_path):
    with BagWriter(tmp_path / "plain") as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    assert mcap_records(tmp_path / "plain")["roller_twin"] == {"version": __version__, "parameters": ""}
    with pytest.raises(ValueError):
        nodes_from_yaml("- not a parameter file")
