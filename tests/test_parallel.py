"""The parallel layer's error boundary: a unit that fails names the stage, the unit and the cause."""
import json

import pytest

from lfpid.errors import LfpidError, UnitError, unmasked
from lfpid.parallel import Unit, resume, run_parallel, unit_name
from lfpid.robots import load_robot


def test_a_failing_unit_on_another_process_names_the_stage_the_unit_and_the_cause():
    tasks = [{"s": "{}"}, {"s": "{"}]
    with pytest.raises(UnitError, match=r"^decoding \[s=\{\]: JSONDecodeError: Expecting property name"):
        list(run_parallel(json.loads, tasks, workers=2, progress=False, desc="decoding"))


def test_bad_input_in_a_unit_stays_an_lfpid_error_and_gains_the_units_name():
    with pytest.raises(LfpidError, match=r"^loading \[spec=no-such-robot\]: "):
        list(run_parallel(load_robot, [{"spec": "no-such-robot"}], progress=False, desc="loading"))


def test_a_resumed_stage_names_the_failing_unit_by_its_record(tmp_path):
    units = [Unit(tmp_path / "a.json", "k", {"s": "{}"}), Unit(tmp_path / "b.json", "k", {"s": "[1,"})]
    with pytest.raises(UnitError, match=rf"^cells \[{tmp_path / 'b.json'}\]: JSONDecodeError"):
        resume(units, json.loads, progress=False, desc="cells")
    assert (tmp_path / "a.json").exists() and not (tmp_path / "b.json").exists()    # the finished one kept


def test_a_unit_is_named_by_its_id_first():
    assert unit_name({"urdf": "r.urdf", "variant_id": "v7", "seed": 0}) == "variant_id v7"
    assert unit_name({"seed": 3, "steps": 10}) == "seed=3, steps=10"
    assert unit_name({"job": {"a": 1}}) == "a unit with no scalar argument"


def _broken(x):
    raise ValueError("planted")


def test_scipys_de_hides_an_objectives_value_error_and_unmasked_lets_it_through():
    from scipy.optimize import differential_evolution

    with pytest.raises(RuntimeError, match="map-like callable"):
        differential_evolution(_broken, [(0, 1)], maxiter=1, popsize=5, rng=0)
    with pytest.raises(UnitError, match=r"^the toy objective at \[[0-9.]+\]: ValueError: planted$"):
        differential_evolution(unmasked(_broken, "the toy objective"), [(0, 1)], maxiter=1, popsize=5, rng=0)


def test_unmasked_passes_other_exceptions_unchanged():
    class Spent(Exception):
        pass

    def spent(x):
        raise Spent

    with pytest.raises(Spent):
        unmasked(spent, "x")([0.0])
