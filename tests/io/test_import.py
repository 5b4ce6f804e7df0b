"""Importing lab files (TDMS, LVM, delimited text) and checking a campaign (issue 11).

Round trips: the virtual tunnel's campaign is exported by the test to each source format
(TDMS written with npTDMS, LVM and CSV as LabVIEW and a home-grown program write them),
imported, and reduced: the coefficients must equal the HDF5 path's within 1e-9.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import cv2
import h5py
import numpy as np
import pytest
import xarray as xr

from pipeline.cli import main
from pipeline.virtual_tunnel import DEMO_CONDITIONS, BalanceDemoSettings, PspDemoSettings, write_demo_campaign

pytestmark = pytest.mark.slow

TINY = BalanceDemoSettings(
    alpha_deg=(0.0, 45.0, 90.0), sigma_deg=(0.0, 90.0, 180.0, 270.0), wind_on_s=3.0, wind_off_s=2.0, no_load_s=2.0, settle_s=5.0, seed=20261216
)
ATTRIBUTES = ("run_id", "kind", "alpha_deg", "sigma_deg", "start_utc", "wind_off_run", "p_atm_pa", "t_air_k", "speed_nominal_mps")
#: The A/D rail in volts: +32767 counts of a 16-bit, +-10 V converter.
RAIL_V = 32767 * 10.0 / 32768


def _map(source: str, channels, q_channel) -> str:
    run = "\n".join(f'{k} = "property:{k}"' for k in ATTRIBUTES)
    return f"""format = "rugby-import-map/1"
source = "{source}"

[bridges]
channels = {list(channels)!r}
unit = "V"
gain = 1000.0
excitation_v = 5.0
clip_v = {RAIL_V!r}
adc_bits = 16
adc_range_v = 10.0

[dynamic_pressure]
channel = "{q_channel}"

[run]
{run}
sample_rate_hz = "channel"
""".replace("'", '"')


def _logs(raw: Path):
    for path in sorted((raw / "balance" / "runs").glob("*.h5")):
        with h5py.File(path, "r") as handle:
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in handle.attrs.items()}
            volts = handle["counts"][...].astype(float) * 10.0 / 32768
            yield path, attrs, volts, handle["q_pa"][...].astype(float)


def _properties(attrs):
    props = {}
    for key in ATTRIBUTES:
        if key in attrs:
            value = attrs[key]
            props[key] = value.item() if hasattr(value, "item") else value
    return props


def export_tdms(raw: Path, folder: Path):
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    folder.mkdir(parents=True)
    for path, attrs, volts, q in _logs(raw):
        with TdmsWriter(folder / f"{path.stem}.tdms") as writer:
            step = {"wf_increment": 1.0 / float(attrs["sample_rate_hz"])}
            channels = [ChannelObject("Balance", f"B{k + 1}", volts[:, k], properties=step) for k in range(6)]
            writer.write_segment([RootObject(_properties(attrs)), GroupObject("Balance"), *channels, ChannelObject("Tunnel", "q_pa", q)])


def _text_value(value):
    return repr(float(value)) if isinstance(value, (float, np.floating)) else str(value)


def export_lvm(raw: Path, folder: Path):
    folder.mkdir(parents=True)
    names = [f"B{k + 1}" for k in range(6)] + ["q_pa"]
    for path, attrs, volts, q in _logs(raw):
        dt = 1.0 / float(attrs["sample_rate_hz"])
        header = [
            "LabVIEW Measurement\t",
            "Writer_Version\t2",
            "Reader_Version\t2",
            "Separator\tTab",
            "Decimal_Separator\t.",
            "Multi_Headings\tNo",
            "X_Columns\tOne",
        ]
        header += [f"{k}\t{_text_value(v)}" for k, v in _properties(attrs).items()]
        header += [
            "***End_of_Header***",
            "\t",
            f"Channels\t{len(names)}\t",
            "Samples\t" + "\t".join([str(len(q))] * len(names)),
            "Delta_X\t" + "\t".join([repr(dt)] * len(names)),
            "***End_of_Header***",
        ]
        header.append("X_Value\t" + "\t".join(names) + "\tComment")
        table = np.column_stack([np.arange(len(q)) * dt, volts, q])
        rows = ["\t".join(repr(float(v)) for v in row) for row in table]
        (folder / f"{path.stem}.lvm").write_text("\n".join(header + rows) + "\n")


def export_csv(raw: Path, folder: Path):
    folder.mkdir(parents=True)
    for path, attrs, volts, q in _logs(raw):
        dt = 1.0 / float(attrs["sample_rate_hz"])
        lines = [f"# {k}: {_text_value(v)}" for k, v in _properties(attrs).items()]
        lines.append("time_s,B1,B2,B3,B4,B5,B6,q_pa")
        table = np.column_stack([np.arange(len(q)) * dt, volts, q])
        lines += [",".join(repr(float(v)) for v in row) for row in table]
        (folder / f"{path.stem}.csv").write_text("\n".join(lines) + "\n")


EXPORTS = {
    "tdms": (export_tdms, [f"Balance/B{k + 1}" for k in range(6)], "Tunnel/q_pa"),
    "lvm": (export_lvm, [f"B{k + 1}" for k in range(6)], "q_pa"),
    "csv": (export_csv, [f"B{k + 1}" for k in range(6)], "q_pa"),
}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    raw = tmp_path_factory.mktemp("import") / "raw"
    write_demo_campaign(raw, TINY, psp=None)
    out = raw.parent / "hdf5_out"
    assert main(["tables", "--raw", str(raw), "--out", str(out), "--no-plots"]) == 0
    return raw, xr.open_dataset(out / "tables" / "coefficients.nc").load()


def _empty_campaign(raw: Path, target: Path) -> Path:
    (target / "balance").mkdir(parents=True)
    shutil.copy(raw / "campaign.toml", target / "campaign.toml")
    for name in ("calibration.toml", "loadings.csv"):
        shutil.copy(raw / "balance" / name, target / "balance" / name)
    return target


@pytest.mark.parametrize("source", sorted(EXPORTS))
def test_round_trip_gives_the_hdf5_coefficients(source, campaign, tmp_path, capsys):
    raw, table = campaign
    export, channels, q_channel = EXPORTS[source]
    files = tmp_path / "lab"
    export(raw, files)
    mapping = tmp_path / "map.toml"
    mapping.write_text(_map(source, channels, q_channel))
    target = _empty_campaign(raw, tmp_path / "imported")
    assert main(["import", "--map", str(mapping), "--into", str(target), str(files)]) == 0, capsys.readouterr().err
    assert "26 files read, 26 runs written" in capsys.readouterr().out
    out = tmp_path / "out"
    assert main(["tables", "--raw", str(target), "--out", str(out), "--no-plots"]) == 0
    imported = xr.open_dataset(out / "tables" / "coefficients.nc")
    for name in ("CD", "CL", "CY", "CM", "CD_std_error", "CY_std_error"):
        np.testing.assert_allclose(imported[name].values, table[name].values, rtol=0, atol=1e-9, err_msg=name)
    with h5py.File(next((target / "balance" / "runs").glob("*.h5"))) as handle:
        assert "outputs_mv_v" in handle and handle["outputs_mv_v"].dtype == np.float64


def _tree(folder: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode() + path.read_bytes())
    return digest.hexdigest()


def test_bad_source_files_are_refused_one_line_each(campaign, tmp_path, capsys):
    from nptdms import ChannelObject, RootObject, TdmsWriter

    raw, _ = campaign
    lab = tmp_path / "lab"
    export_tdms(raw, lab)
    export_csv(raw, tmp_path / "labcsv")
    export_lvm(raw, tmp_path / "lablvm")
    files = sorted(lab.glob("*.tdms"))
    # A missing channel, a channel of another length, a property the map names but the
    # file lacks, an unreadable file.
    with TdmsWriter(files[0]) as writer:
        writer.write_segment([RootObject({"run_id": "0001"}), *[ChannelObject("Balance", f"B{k + 1}", np.zeros(100)) for k in range(5)]])
    with TdmsWriter(files[1]) as writer:
        writer.write_segment(
            [
                RootObject({"run_id": "0002", "kind": "wind_off", "start_utc": "2026-12-01T09:00:00Z"}),
                *[ChannelObject("Balance", f"B{k + 1}", np.zeros(100 + k), properties={"wf_increment": 0.001}) for k in range(6)],
                ChannelObject("Tunnel", "q_pa", np.zeros(100)),
            ]
        )
    with TdmsWriter(files[2]) as writer:
        writer.write_segment(
            [
                RootObject({"kind": "wind_off"}),
                *[ChannelObject("Balance", f"B{k + 1}", np.zeros(200), properties={"wf_increment": 0.001}) for k in range(6)],
                ChannelObject("Tunnel", "q_pa", np.zeros(200)),
            ]
        )
    files[3].write_bytes(b"TDSm garbage, not a TDMS file at all" * 10)
    mapping = tmp_path / "map.toml"
    mapping.write_text(_map("tdms", EXPORTS["tdms"][1], EXPORTS["tdms"][2]))
    target = _empty_campaign(raw, tmp_path / "imported")
    capsys.readouterr()
    status = main(["import", "--map", str(mapping), "--into", str(target), str(lab)])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 1
    assert "Traceback" not in captured.err
    assert len(lines) == 4, lines
    assert files[0].name in lines[0] and "'Balance/B6' is not in the file" in lines[0]
    assert files[1].name in lines[1] and "samples" in lines[1]
    assert files[2].name in lines[2] and "run_id" in lines[2] and "lacks" in lines[2]
    assert files[3].name in lines[3] and "not a readable TDMS file" in lines[3]
    assert "26 files read, 22 runs written" in captured.out
    # A non-numeric cell in delimited text and in LVM: named by channel and row.
    for source, folder, suffix in (("csv", tmp_path / "labcsv", ".csv"), ("lvm", tmp_path / "lablvm", ".lvm")):
        bad = sorted(folder.glob(f"*{suffix}"))[5]
        text = bad.read_text().splitlines()
        row = next(k for k, line in enumerate(text) if line[:1].isdigit() and k > 20)
        cells = text[row].split("," if source == "csv" else "\t")
        cells[3] = "n/a"
        text[row] = ("," if source == "csv" else "\t").join(cells)
        bad.write_text("\n".join(text) + "\n")
        m = tmp_path / f"{source}.toml"
        m.write_text(_map(source, EXPORTS[source][1], EXPORTS[source][2]))
        status = main(["import", "--map", str(m), "--into", str(tmp_path / f"into_{source}"), str(bad)])
        captured = capsys.readouterr()
        assert status == 2 and "Traceback" not in captured.err  # nothing else to convert
        assert bad.name in captured.err and "B3" in captured.err and "not a number" in captured.err, captured.err


def test_import_never_overwrites_a_run(campaign, tmp_path, capsys):
    raw, _ = campaign
    export_csv(raw, tmp_path / "lab")
    mapping = tmp_path / "map.toml"
    mapping.write_text(_map("csv", EXPORTS["csv"][1], EXPORTS["csv"][2]))
    target = _empty_campaign(raw, tmp_path / "imported")
    assert main(["import", "--map", str(mapping), "--into", str(target), str(tmp_path / "lab")]) == 0
    before = _tree(target)
    capsys.readouterr()
    assert main(["import", "--map", str(mapping), "--into", str(target), str(tmp_path / "lab")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 26 and all("exists already; not overwritten" in line for line in err)
    assert _tree(target) == before


def test_a_bad_map_is_one_line(tmp_path, capsys):
    mapping = tmp_path / "map.toml"
    mapping.write_text('format = "rugby-import-map/1"\nsource = "xlsx"\n')
    assert main(["import", "--map", str(mapping), "--into", str(tmp_path / "c"), str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "map.toml" in err[0] and "xlsx" in err[0]


def test_check_names_every_problem_in_one_run(campaign, tmp_path, capsys):
    raw, _ = campaign
    broken = tmp_path / "raw"
    shutil.copytree(raw, broken)
    runs = broken / "balance" / "runs"
    (runs / "0003.h5").write_bytes(b"not hdf5")
    with h5py.File(runs / "0005.h5", "r+") as handle:
        counts = handle["counts"][...]
        counts[10, 1] = 32767
        handle["counts"][...] = counts
    with h5py.File(runs / "0007.h5", "r+") as handle:
        handle.attrs["sample_rate_hz"] = 500.0
    (runs / "0008.h5").unlink()  # the wind-off of 0009
    (runs / "0026.h5").unlink()  # the closing no-load
    lines = (broken / "balance" / "loadings.csv").read_text().splitlines()
    lines[4] = lines[4].replace(lines[4].split(",")[-1], "x")
    (broken / "balance" / "loadings.csv").write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert main(["check", "--raw", str(broken)]) == 1
    captured = capsys.readouterr()
    err = captured.err
    assert "Traceback" not in err
    for expected in (
        "0003.h5: not a readable HDF5",
        "0005.h5: 1 clipped samples",
        "0007.h5: sample_rate_hz 500",
        "0009.h5: its wind-off run '0008' is not in the campaign",
        "no no_load acquisition after the last wind-on run",
        "loadings.csv: row 5",
    ):
        assert expected in err, (expected, err)
    assert len(err.strip().splitlines()) == 6
    assert "balance: 24 logs" in captured.out and "check: 6 problem(s)" in captured.out
    assert main(["check", "--raw", str(raw)]) == 0
    assert "check: no problems" in capsys.readouterr().out


def test_psp_stacks_equal_single_frames(tmp_path, capsys):
    raw = tmp_path / "raw"
    psp = PspDemoSettings(conditions=tuple(c for c in DEMO_CONDITIONS if c.id == "a90_s60"), frames=4, dark_frames=2)
    write_demo_campaign(raw, psp=psp, balance=False)
    assert main(["psp", "--raw", str(raw), "--out", str(tmp_path / "frames"), "--no-plots"]) == 0
    condition = raw / "psp" / "conditions" / "a90_s60"
    for kind in ("dark", "off", "on"):
        paths = sorted(condition.glob(f"{kind}_*.tif"))
        assert cv2.imwritemulti(str(condition / f"{kind}.tif"), [cv2.imread(str(p), cv2.IMREAD_UNCHANGED) for p in paths])
        for p in paths:
            p.unlink()
    assert main(["psp", "--raw", str(raw), "--out", str(tmp_path / "stacks"), "--no-plots"]) == 0
    frames = xr.open_dataset(tmp_path / "frames" / "psp" / "a90_s60.nc")
    stacks = xr.open_dataset(tmp_path / "stacks" / "psp" / "a90_s60.nc")
    np.testing.assert_array_equal(frames["cp"].values, stacks["cp"].values)
    capsys.readouterr()
    assert main(["check", "--raw", str(raw)]) == 0
    assert "2 dark, 4 wind-off, 4 wind-on stacks" in capsys.readouterr().out


def _drop_column(path: Path, name: str, delimiter: str) -> None:
    lines = path.read_text().splitlines()
    header = next(k for k, line in enumerate(lines) if line.split(delimiter)[:2] in (["time_s", "B1"], ["X_Value", "B1"]))
    j = lines[header].split(delimiter).index(name)
    lines[header:] = [delimiter.join(c for i, c in enumerate(line.split(delimiter)) if i != j) for line in lines[header:]]
    path.write_text("\n".join(lines) + "\n")


def _drop_property(path: Path, name: str) -> None:
    path.write_text("\n".join(line for line in path.read_text().splitlines() if not (line.startswith(f"# {name}:") or line.startswith(f"{name}\t"))) + "\n")


@pytest.mark.parametrize("source", ["csv", "lvm"])
def test_bad_text_files_are_refused_one_line_each(source, campaign, tmp_path, capsys):
    raw, _ = campaign
    export, channels, q_channel = EXPORTS[source]
    lab = tmp_path / "lab"
    export(raw, lab)
    files = sorted(lab.glob(f"*.{source}"))
    delimiter = "," if source == "csv" else "\t"
    _drop_column(files[0], "B6", delimiter)  # a missing channel
    _drop_property(files[1], "run_id")  # a property the map names but the file lacks
    files[2].write_bytes(b"\xff\xfe\x00 binary, not text \x00" * 50)  # an unreadable file
    mapping = tmp_path / "map.toml"
    mapping.write_text(_map(source, channels, q_channel))
    capsys.readouterr()
    status = main(["import", "--map", str(mapping), "--into", str(_empty_campaign(raw, tmp_path / "imported")), str(lab)])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 1 and "Traceback" not in captured.err
    assert len(lines) == 3, lines
    assert files[0].name in lines[0] and "'B6' is not in the file" in lines[0]
    assert files[1].name in lines[1] and "run_id" in lines[1]
    assert files[2].name in lines[2]
    assert "26 files read, 23 runs written" in captured.out
