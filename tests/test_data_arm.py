"""data/arm/: the committed streams are what `python -m kneelib data arm` makes, and they describe themselves."""

import json
from pathlib import Path

import numpy as np
import pytest

from kneelib.__main__ import DATASETS, main, writer
from kneelib.limb.model import patient
from kneelib.sim import rehab
from kneelib.sim.reproducibility import ARM, assert_reproduces

DATA = Path(__file__).resolve().parents[1] / "data" / "arm"


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("arm")
    assert main(["data", "arm", "--fast", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def committed_manifest():
    return json.loads((DATA / "manifest.json").read_text())


def load(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


def test_manifest_lists_every_committed_stream_with_its_patient_and_seed(committed_manifest):
    files = sorted(p.name for p in DATA.glob("*.csv"))
    assert files == sorted(e["file"] for e in committed_manifest["streams"])
    assert len(files) == len(rehab.ARM_STREAMS)
    assert committed_manifest["seed"] == rehab.SEED and committed_manifest["rate_hz"] == 500.0
    for e in committed_manifest["streams"]:
        assert e["upper_arm_m"] == patient(e["patient"]).upper_arm
    assert sum(p.stat().st_size for p in DATA.iterdir()) < 7_000_000  # a few MB: 8 streams, 6.1 MB


@pytest.mark.parametrize("patient_name, movement_name", rehab.ARM_STREAMS)
def test_regenerated_start_of_each_stream_matches_the_committed_file(regenerated, patient_name, movement_name):
    name = rehab.stream_name(patient_name, movement_name) + ".csv"
    header, new = load(regenerated / name)
    header_c, old = load(DATA / name)
    assert header == header_c == rehab.csv_columns()
    assert len(new) == int(rehab.FAST_DURATION * 500) + 1 and len(old) > len(new)
    # within the CSV's resolution, the measured cross-machine tolerance (data/README.md, "Reproducible")
    c = assert_reproduces(regenerated / name, DATA / name, ARM, prefix=True)
    assert c.rows == len(new) and set(c.worst) == {"s", "m", "1"}


def test_committed_streams_are_500_hz_with_a_fixed_shoulder_and_rigid_segments(committed_manifest):
    for e in committed_manifest["streams"]:
        s = rehab.read_stream_csv(DATA / e["file"])
        assert len(s.t) == e["samples"]
        np.testing.assert_allclose(np.diff(s.t), 0.002, atol=1e-9)
        np.testing.assert_allclose(s.shoulder, np.tile(e["shoulder_m"], (len(s.t), 1)), atol=1e-6)
        np.testing.assert_allclose(np.linalg.norm(s.elbow - s.shoulder, axis=1), e["upper_arm_m"], atol=2e-6)
        np.testing.assert_allclose(np.linalg.norm(s.wrist - s.elbow, axis=1), e["forearm_m"], atol=2e-6)


def test_recorded_tcp_frames_give_the_true_elbow_to_within_the_orthosis_slack(committed_manifest):
    e = committed_manifest["streams"][0]
    s = rehab.read_stream_csv(DATA / e["file"])
    F, f, H, h = s.measurements()
    q_e = e["orthoses"]["forearm"]["distance_m"]
    err = np.linalg.norm(F - q_e * f - s.elbow, axis=1)
    assert 2e-4 < np.sqrt(np.mean(err**2)) < 6e-3  # millimetres: realistic noise, neither none nor a blunder


def test_cli_names_its_data_sets_and_refuses_fast_data_over_the_committed_files(capsys):
    assert "arm" in DATASETS and writer("arm") is rehab.write_arm_data
    with pytest.raises(SystemExit, match="--out"):
        main(["data", "arm", "--fast"])
    with pytest.raises(SystemExit, match="unknown data set"):
        main(["data", "knee-nope", "--out", "/nonexistent"])
    with pytest.raises(ValueError, match="unknown data set"):
        writer("nope")


def test_regenerated_first_repeated_session_matches_the_committed_file_and_reads_back(tmp_path):
    """data/arm-repeats/: `data arm-repeats --fast` writes the first seed's sessions, the start of the committed
    file within ARM_REPEATS; read back, they are the RepeatStudy that simulate_repeats returns (12 digits)."""
    from kneelib.sim.reproducibility import ARM_REPEATS
    from kneelib.studies import arm_streams as st

    assert main(["data", "arm-repeats", "--fast", "--out", str(tmp_path)]) == 0
    new, old = tmp_path / st.REPEAT_FILE, st.REPEAT_DIR / st.REPEAT_FILE
    c = assert_reproduces(new, old, ARM_REPEATS, prefix=True)
    assert c.rows == len(st.repeat_designs()) and set(c.worst) == {"m"}
    fresh, back = st.simulate_repeats(st.REPEAT_SEEDS[:1]), st.read_repeats(new)
    for design, r in fresh.items():
        b = back[design]
        assert b.seeds.tolist() == r.seeds.tolist() == [1]
        for field in st.FIELDS:
            np.testing.assert_allclose(b.estimates[field], r.estimates[field], rtol=1e-11)
            np.testing.assert_allclose(b.std_errors_robust[field], r.std_errors_robust[field], rtol=1e-11)
        for name in st.ERROR_NAMES:
            np.testing.assert_allclose(b.errors[name], r.errors[name], rtol=1e-11, atol=1e-15)
    committed = st.read_repeats()
    assert all(r.seeds.tolist() == list(st.REPEAT_SEEDS) for r in committed.values())
    with pytest.raises(ValueError, match="data arm-repeats"):
        st.read_repeats(tmp_path / "nowhere.csv")
