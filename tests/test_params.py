"""Parameter set: Table 1 values, derived quantities, validation with clear errors."""

from __future__ import annotations

import json
import math

import pytest

from gear_env.params import GearParams


def test_derived_geometry_matches_table_1():
    g = GearParams().geometry
    assert g.contact_ratio == pytest.approx(1.7002, abs=5e-5)
    assert g.base_radius_pinion * 1e3 == pytest.approx(31.715, abs=1e-3)
    assert g.base_radius_gear * 1e3 == pytest.approx(64.604, abs=1e-3)
    assert g.tip_radius_pinion * 1e3 == pytest.approx(36.25)
    assert g.tip_radius_gear * 1e3 == pytest.approx(71.25)
    assert g.centre_distance * 1e3 == pytest.approx(102.5)
    assert g.base_pitch * 1e3 == pytest.approx(7.380, abs=1e-3)
    assert g.equivalent_mass == pytest.approx(0.3226, abs=1e-4)


def test_natural_frequency_and_static_deflection():
    p = GearParams()
    k_mean = p.geometry.contact_ratio * p.mesh.pair_stiffness
    assert p.mean_mesh_stiffness == pytest.approx(k_mean)
    assert p.natural_frequency == pytest.approx(math.sqrt(k_mean / p.geometry.equivalent_mass))
    assert p.static_deflection == pytest.approx(p.load.mean_mesh_force / k_mean)
    assert p.mesh_frequency(1.0) == pytest.approx(p.natural_frequency / (2 * math.pi))


@pytest.mark.parametrize(
    "dotted, value, word",
    [
        ("mesh.pair_stiffness", -1.0, "mesh.pair_stiffness"),
        ("bearing.stiffness", float("nan"), "bearing.stiffness"),
        ("bearing.damping_ratio", float("inf"), "bearing.damping_ratio"),
        ("friction.coefficient", 2.0, "friction.coefficient"),
        ("load.mean_mesh_force", 0.0, "load.mean_mesh_force"),
        ("mesh.stiffness_profile", "wavy", "stiffness_profile"),
        ("geometry.teeth_pinion", 27.5, "teeth_pinion"),
        ("mesh.nonsense", 1.0, "nonsense"),
        ("nonsense", 1.0, "nonsense"),
    ],
)
def test_invalid_values_name_the_field_and_range(dotted, value, word):
    with pytest.raises(ValueError, match=word):
        GearParams().replace(**{dotted: value})


def test_contact_ratio_below_one_is_rejected():
    with pytest.raises(ValueError, match="contact ratio"):
        GearParams().replace(**{"geometry.addendum_coefficient": 0.5, "geometry.pressure_angle": 0.6})


def test_unknown_group_in_dict_and_file_round_trip(tmp_path):
    with pytest.raises(ValueError, match="unknown parameter group"):
        GearParams.from_dict({"gearbox": {}})
    p = GearParams().replace(**{"bearing.stiffness": 6e8})
    path = tmp_path / "p.json"
    p.save(path)
    assert GearParams.from_file(path) == p
    (tmp_path / "partial.json").write_text(json.dumps({"mesh": {"damping_ratio": 0.03}}))
    q = GearParams.from_file(tmp_path / "partial.json")
    assert q.mesh.damping_ratio == 0.03 and q.bearing == GearParams().bearing
    (tmp_path / "p.toml").write_text("[friction]\ncoefficient = 0.02\n")
    assert GearParams.from_file(tmp_path / "p.toml").friction.coefficient == 0.02
    with pytest.raises(ValueError, match="does not exist"):
        GearParams.from_file(tmp_path / "missing.json")


def test_kernel_vector_is_finite_and_params_are_frozen():
    import numpy as np

    p = GearParams()
    assert np.all(np.isfinite(p.kernel_vector(0.52)))
    with pytest.raises(ValueError, match="excitation_frequency"):
        p.kernel_vector(-1.0)
    with pytest.raises(AttributeError):
        p.mesh.pair_stiffness = 1.0  # type: ignore[misc]


def test_toml_and_json_parameter_files(tmp_path):
    from gear_env.params import load_toml

    path = tmp_path / "p.toml"
    path.write_text("[friction]\ncoefficient = 0.03\n")
    assert GearParams.from_file(path).friction.coefficient == 0.03
    with pytest.raises(ValueError, match="broken.toml is not valid TOML"):
        load_toml("[friction\n", "broken.toml")
    (tmp_path / "p.json").write_text('{"friction": {"coefficient": 0.03}}')
    assert GearParams.from_file(tmp_path / "p.json").friction.coefficient == 0.03
