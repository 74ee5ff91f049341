"""Ablation sweeps: one row per combination, reproducible, same table locally and on Dask."""

from __future__ import annotations

import csv
import io
import math

import pytest

from qconvex import InvalidSpecError
from qconvex.sweep import SweepSpec, sweep, sweep_jobs, sweep_spec_from_mapping

SPEC = SweepSpec("two_inertia_joint", ("binomial", "butterworth"), (0, 1),
                 extra_orders=(0, 1), options={"scan_points": (15, 21)}, time_limit=30.0)


def test_jobs_are_the_product_restricted_to_what_each_method_fits():
    jobs = sweep_jobs(SPEC)
    # classical methods take only n = k + q: 2 methods x 2 q x 1 extra x 2 scan_points
    assert len(jobs) == 8
    assert [job.index for job in jobs] == list(range(8))
    assert {job.order - job.relative_degree - job.internal_model_order for job in jobs} == {0}
    assert {dict(job.options)["scan_points"] for job in jobs} == {15, 21}


def test_options_a_method_does_not_take_are_not_swept():
    spec = SweepSpec("two_inertia_joint", ("binomial", "socp"), (0,), options={"pole_updates": (0, 1)})
    jobs = sweep_jobs(spec)
    assert [job.options for job in jobs if job.method == "binomial"] == [()]
    assert [dict(job.options) for job in jobs if job.method == "socp"] == [{"pole_updates": 0},
                                                                          {"pole_updates": 1}]


def test_an_option_no_method_takes_is_a_spec_error_with_a_suggestion():
    spec = SweepSpec("two_inertia_joint", ("binomial",), (0,), options={"scan_pionts": (11, 21)})
    with pytest.raises(InvalidSpecError, match=r"option axis 'scan_pionts' is taken by none of the "
                                               r"methods \['binomial'\] \(did you mean 'scan_points'\?\)"):
        sweep_jobs(spec)


def test_the_old_name_of_the_cone_form_is_still_swept():
    """``formulation`` was the SOCP's cone form before ``cone_form``: a sweep over it
    still varies the cone form (make_route maps the name, with a DeprecationWarning)."""
    spec = SweepSpec("two_inertia_joint", ("socp", "binomial"), (0,),
                     options={"formulation": ("stacked", "separate")})
    jobs = sweep_jobs(spec)
    assert [dict(job.options).get("formulation") for job in jobs if job.method == "socp"] == \
        ["stacked", "separate"]
    assert all(job.options == () for job in jobs if job.method == "binomial")


@pytest.fixture(scope="module")
def serial_table():
    return sweep(SPEC, parallel=False)


def test_one_row_per_combination_with_verified_results(serial_table):
    rows = serial_table.rows
    assert len(rows) == len(sweep_jobs(SPEC))
    assert all(row.error == "" and row.status == "converged" and row.gamma > 0 for row in rows)
    # the scan density does not change the tuned optimum beyond the refinement tolerance
    by_key = {}
    for row in rows:
        by_key.setdefault((row.method, row.internal_model_order), []).append(row.gamma)
    for gammas in by_key.values():
        assert max(gammas) == pytest.approx(min(gammas), rel=1e-4)


def test_sweep_is_reproducible_and_parallel_equals_serial(serial_table):
    parallel = sweep(SPEC, max_workers=2)
    assert parallel.records(include_time=False) == serial_table.records(include_time=False)


def test_dask_cluster_gives_the_same_table(serial_table):
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    with distributed.Client(cluster) as client:
        table = sweep(SPEC, client=client)
    cluster.close()
    assert table.records(include_time=False) == serial_table.records(include_time=False)


def test_failures_become_rows_not_exceptions():
    spec = SweepSpec("two_inertia_joint", ("binomial",), (0,), options={"bandwidth_range": ((5.0, 1.0),)})
    (row,) = sweep(spec, parallel=False).rows
    assert math.isnan(row.gamma) and math.isnan(row.robustness_norm) and not row.succeeded
    assert row.error.startswith("InvalidOptionError: design(method='binomial'): bandwidth_range must be")


def test_exports_are_tidy(serial_table):
    text = serial_table.to_csv()
    records = list(csv.DictReader(io.StringIO(text)))
    assert len(records) == len(serial_table.rows)
    assert "option.scan_points" in records[0] and "gamma" in records[0]
    assert serial_table.to_markdown().count("\n") == len(serial_table.rows) + 1
    assert '"method": "binomial"' in serial_table.to_json()


@pytest.mark.parametrize("data, message", [
    ({"methods": ["binomial"]}, "missing field 'case'"),
    ({"case": "moon", "methods": ["binomial"]}, "field 'case' = 'moon': expected one of"),
    ({"case": "hdd_nss_v", "methods": ["binomial"]},
     "field 'case' = 'hdd_nss_v' \\(did you mean 'hdd_nss_v2'\\?\\): expected one of"),
    ({"case": "two_inertia_joint", "methods": []}, "field 'methods' = \\[\\]: expected a non-empty list"),
    ({"case": "two_inertia_joint", "methods": ["binomial"], "internal_model_orders": [0.5]},
     "field 'internal_model_orders' = \\[0.5\\]: expected a non-empty list of integers"),
    ({"case": "two_inertia_joint", "methods": ["binomial"], "options": {"scan_points": 3}},
     "field 'options.scan_points' = 3: expected a non-empty list"),
    ({"case": "two_inertia_joint", "methods": ["binomial"], "time_limit": -1},
     "field 'time_limit' = -1: expected a positive number"),
    ({"case": "two_inertia_joint", "methods": ["binomial"], "colour": "red"}, "unknown field\\(s\\) \\['colour'\\]"),
])
def test_bad_sweep_specs_name_the_field(data, message):
    with pytest.raises(InvalidSpecError, match=message):
        sweep_spec_from_mapping(data)


def test_unknown_method_in_a_sweep_is_rejected():
    with pytest.raises(InvalidSpecError, match=r"unknown method\(s\) \['magic'\]"):
        sweep_jobs(SweepSpec("two_inertia_joint", ("magic",)))
