"""sweep.rrd: a study's metrics against speed, read back equal to the study's rows.

The reference is :func:`quartercar_mj.studies.table.study_rows` of a small real study (passive
and LQR on the light vehicle) and the file's own reader (``rerun.chunk``).
"""

from __future__ import annotations

import concurrent.futures as cf
import math

import numpy as np
import pytest
import rerun.chunk as rc

from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RoadSpec
from quartercar_mj.store import Store
from quartercar_mj.studies.execute import run_studies
from quartercar_mj.studies.grid import Study, Variant
from quartercar_mj.studies.table import study_rows
from quartercar_mj.viz.readback import rrd_blueprint_views, rrd_component
from quartercar_mj.viz.sweep import TIMELINE, metric_names, speed_index, write_sweep_rrd
from quartercar_mj.viz.validate import verify_rrd


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    study = Study(
        name="viz",
        title="viz test",
        vehicles=(vehicle("light"),),
        roads=(RoadSpec("sine"),),
        speeds_mps=(2.0, 5.5, 11.25),
        variants=(Variant("passive", ControllerSpec("passive")), Variant("lqr", ControllerSpec("lqr"))),
        reference=ControllerSpec("lqr"),
        duration_s=1.0,
    )
    with Store(tmp_path_factory.mktemp("s") / "store.sqlite") as store:
        with cf.ThreadPoolExecutor(1) as ex:
            run_studies([study], store, ex, progress=False)
        return study_rows(study, store)


def test_sweep_round_trip_equals_rows(rows, tmp_path):
    path = write_sweep_rrd(rows, tmp_path / "sweep.rrd")
    assert verify_rrd(path).ok
    metrics = metric_names(rows)
    assert "rms_zdd_s_mps2" in metrics and "speed_mps" not in metrics and "vehicle.k_s_Npm" not in metrics
    for label in ("passive", "lqr"):
        mine = sorted((r for r in rows if r["label"] == label), key=lambda r: r["speed_mps"])
        for metric in ("rms_zdd_s_mps2", "peak_susp_travel_m"):
            speeds, vals = rrd_component(path, f"/sweep/light/sine/{metric}/{label}", "Scalars:scalars", TIMELINE)
            np.testing.assert_array_equal(speeds, [speed_index(r["speed_mps"]) for r in mine])
            np.testing.assert_array_equal([v[0] for v in vals], [r[metric] for r in mine])


def test_sweep_has_its_own_timeline_and_blueprint(rows, tmp_path):
    path = write_sweep_rrd(rows, tmp_path / "sweep.rrd", metrics=["rms_zdd_s_mps2"])
    reader = rc.RrdReader(str(path))
    assert reader.blueprints()
    entities = {ch.entity_path for ch in reader.store().stream() if ch.entity_path.startswith("/sweep/")}
    assert entities == {"/sweep/light/sine/rms_zdd_s_mps2/passive", "/sweep/light/sine/rms_zdd_s_mps2/lqr"}
    assert speed_index(11.25) == 1125


def test_sweep_plots_only_metrics_present_with_one_label_per_series(rows, tmp_path):
    """A metric without any value (a normalized metric of a study without reference) gets no
    plot, a series without any value no entity; every series is one line, one legend entry."""
    sparse = [{**r, "norm_x": None, "J": r["J"] if r["label"] == "lqr" else math.nan} for r in rows]
    path = write_sweep_rrd(sparse, tmp_path / "sweep.rrd", metrics=["rms_zdd_s_mps2", "norm_x", "J"])
    views = rrd_blueprint_views(path)
    assert set(views) == {"rms_zdd_s_mps2", "J"}
    assert views["J"]["origin"] == "/sweep/light/sine/J"
    components: dict[str, set[str]] = {}
    names: dict[str, list] = {}
    for ch in rc.RrdReader(str(path)).store().stream():
        if ch.entity_path.startswith("/sweep/"):
            batch = ch.to_record_batch()
            components.setdefault(ch.entity_path, set()).update(c for c in batch.schema.names if ":" in c)
            if "SeriesLines:names" in batch.schema.names:
                names[ch.entity_path] = batch.column("SeriesLines:names").to_pylist()[-1]
    assert set(components) == {
        "/sweep/light/sine/rms_zdd_s_mps2/passive",
        "/sweep/light/sine/rms_zdd_s_mps2/lqr",
        "/sweep/light/sine/J/lqr",
    }
    for entity, comps in components.items():
        # SeriesPoints next to SeriesLines was a second visualizer: a second legend entry.
        assert not [c for c in comps if c.startswith("SeriesPoints:")], entity
        assert names[entity] == [entity.rsplit("/", 1)[1]]

    # A series of a single speed draws no line: it is one marker, still one entry.
    one = write_sweep_rrd([r for r in rows if r["speed_mps"] == 2.0], tmp_path / "one.rrd", metrics=["J"])
    markers = set()
    for ch in rc.RrdReader(str(one)).store().stream():
        if ch.entity_path.startswith("/sweep/"):
            cols = ch.to_record_batch().schema.names
            assert not [c for c in cols if c.startswith("SeriesLines:")], ch.entity_path
            if "SeriesPoints:names" in cols:
                markers.add(ch.entity_path)
    assert markers == {"/sweep/light/sine/J/passive", "/sweep/light/sine/J/lqr"}


def test_sweep_rejects_bad_rows(tmp_path):
    with pytest.raises(ValueError, match="at least one row"):
        write_sweep_rrd([], tmp_path / "s.rrd")
    with pytest.raises(ValueError, match="speed_mps"):
        write_sweep_rrd([{"label": "a", "j": 1.0}], tmp_path / "s.rrd")
    assert list(tmp_path.iterdir()) == []
