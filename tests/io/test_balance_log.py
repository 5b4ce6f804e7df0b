"""The balance-log reader: round trips of valid files and one-line errors for bad ones."""

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.errors import RawDataError
from pipeline.io.balance_log import read_balance_log, read_balance_log_header
from pipeline.io.raw_writers import write_balance_log


def _attrs(**over):
    attrs = {
        "format": "rugby-balance-log/1",
        "run_id": "0042",
        "kind": "wind_on",
        "alpha_deg": 30.0,
        "sigma_deg": 60.0,
        "start_utc": "2026-12-01T09:00:00.000Z",
        "sample_rate_hz": 1000.0,
        "adc_bits": 16,
        "adc_range_v": 10.0,
        "gain": 1000.0,
        "excitation_v": 5.0,
        "wind_off_run": "0041",
        "p_atm_pa": 101000.0,
        "t_air_k": 293.0,
        "speed_nominal_mps": 15.0,
    }
    attrs.update(over)
    return {k: v for k, v in attrs.items() if v is not None}


def _write(path, n=500, counts=None, **over):
    counts = np.zeros((n, 6), dtype=np.int16) if counts is None else counts
    return write_balance_log(path, counts, np.full(counts.shape[0], 135.0), _attrs(**over))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    counts=st.lists(st.integers(-32768, 32767), min_size=600, max_size=600),
    alpha=st.floats(0.0, 90.0),
    sigma=st.floats(0.0, 359.999),
    gain=st.one_of(st.floats(1.0, 5000.0), st.lists(st.floats(1.0, 5000.0), min_size=6, max_size=6)),
)
def test_round_trip(tmp_path, counts, alpha, sigma, gain):
    data = np.array(counts, dtype=np.int16).reshape(100, 6)
    path = write_balance_log(tmp_path / "r.h5", data, np.linspace(0, 1, 100), _attrs(alpha_deg=alpha, sigma_deg=sigma, gain=gain))
    log = read_balance_log(path)
    np.testing.assert_array_equal(log.counts, data)
    assert log.alpha_deg == pytest.approx(alpha)
    assert log.sigma_deg == pytest.approx(sigma % 360.0)
    np.testing.assert_allclose(log.gain, np.broadcast_to(gain, (6,)))
    assert log.run_id == "0042" and log.wind_off_run == "0041"
    assert log.n_samples == 100 and log.duration_s == pytest.approx(0.1)


@pytest.mark.parametrize(
    "over, fragment",
    [
        ({"format": "something-else/2"}, "format"),
        ({"kind": "windy"}, "kind"),
        ({"alpha_deg": 120.0}, "alpha_deg"),
        ({"alpha_deg": float("nan")}, "alpha_deg"),
        ({"sample_rate_hz": -1.0}, "sample_rate_hz"),
        ({"p_atm_pa": 5.0}, "p_atm_pa"),
        ({"t_air_k": "warm"}, "t_air_k"),
        ({"start_utc": "yesterday"}, "start_utc"),
        ({"wind_off_run": None}, "wind_off_run"),
        ({"gain": [1.0, 2.0]}, "gain"),
        ({"run_id": None}, "run_id"),
    ],
)
def test_nonsense_attributes_are_named(tmp_path, over, fragment):
    path = _write(tmp_path / "bad.h5", **over)
    with pytest.raises(RawDataError) as info:
        read_balance_log(path)
    message = str(info.value)
    assert str(path) in message and fragment in message and "\n" not in message


def test_not_hdf5(tmp_path):
    path = tmp_path / "junk.h5"
    path.write_text("this is not HDF5")
    with pytest.raises(RawDataError, match="not a readable HDF5"):
        read_balance_log_header(path)


def test_truncated_file(tmp_path):
    path = _write(tmp_path / "full.h5", n=20000)
    data = path.read_bytes()
    cut = tmp_path / "cut.h5"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(RawDataError) as info:
        read_balance_log(cut)
    assert str(cut) in str(info.value)


def test_missing_dataset_and_wrong_dtype(tmp_path):
    path = tmp_path / "noq.h5"
    with h5py.File(path, "w") as handle:
        handle.create_dataset("counts", data=np.zeros((500, 6), dtype=np.int16))
        for k, v in _attrs().items():
            handle.attrs[k] = v
    with pytest.raises(RawDataError, match="missing dataset 'q_pa'"):
        read_balance_log(path)
    path = tmp_path / "float.h5"
    with h5py.File(path, "w") as handle:
        handle.create_dataset("counts", data=np.zeros((500, 6), dtype=np.float32))
        handle.create_dataset("q_pa", data=np.zeros(500, dtype=np.float32))
        for k, v in _attrs().items():
            handle.attrs[k] = v
    with pytest.raises(RawDataError, match="dtype"):
        read_balance_log(path)


def test_shape_mismatch(tmp_path):
    path = write_balance_log(tmp_path / "m.h5", np.zeros((500, 6), np.int16), np.zeros(499), _attrs())
    with pytest.raises(RawDataError, match="q_pa has shape"):
        read_balance_log(path)


def test_one_line_errors_survive_a_worker_process():
    # Regression: the header pass and PSP conditions run on the parallel map, and a
    # refusal comes back pickled; an exception class with two arguments must rebuild.
    import pickle

    from pipeline.errors import ConfigError, ProductError, RawDataError
    from pipeline.parallel import SchedulerError

    for error in (RawDataError("/raw/r.h5", "bad"), ProductError("/t.nc", "NaN"), ConfigError(None, "x"), SchedulerError("tcp://h:1", "down")):
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error) and str(back) == str(error)
