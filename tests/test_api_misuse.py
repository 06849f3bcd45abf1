"""Every function of ``import memforecast as mf``, misused from a notebook, is refused with an InputError
naming the parameter as the caller typed it (issue 34, item 3).

Each exported function (and each exported class a user constructs with their own input) is called with a
wrong shape (arrays of mismatched lengths, a list of lists where a number belongs), a wrong type (a string
where a number belongs, a dict where a name belongs), a NaN, an inf, and a value in the wrong units where a
check exists (an angle in degrees, a duty cycle in percent). What comes back must be a
:class:`memforecast.errors.InputError` that names the parameter (in backticks in the message, or in
``error.parameter``): never a bare numpy or Python error and never a result. Only invalid input is
passed, so nothing is computed: the functions that need a waveform refuse before generating one.
"""

import math
import signal

import numpy as np
import pytest

import memforecast as mf
from memforecast.errors import InputError

NAN, INF = math.nan, math.inf

#: One binary, valid (each case spoils one parameter of it).
BINARY = dict(mass_msun=1e6, q=1.5, chi1z=0.4, chi2z=0.4, distance_mpc=1e4, inclination=1.0, phase=0.0, psi=0.0,
              ra=1.0, dec=0.3)


def binary(**changes):
    return {**BINARY, **changes}


#: The exported names that are results (built by the functions from their checked input, never from a user's
#: numbers) or errors: not called here.
RESULTS = {"SNRResult", "GridChoice", "GridList", "GridBuild", "Accuracy", "GridSNR", "Forecast", "Systematics",
           "Waterfall", "NoiseStudyResult", "Precision", "Precession", "Fisher", "Thresholds", "SyntheticCatalogs", "Compilation",
           "Report", "FisherResult", "InputError"}

# (function name, the parameter the message must name, keywords)
CASES = [
    # --- compute_snr (one binary, directly: refused before any waveform) ---
    ("compute_snr", "mass_msun", binary(mass_msun="1e6")),
    ("compute_snr", "mass_msun", binary(mass_msun=[[1e6]])),
    ("compute_snr", "q", binary(q=[1.5, 2.0])),
    ("compute_snr", "q", binary(q=NAN)),
    ("compute_snr", "distance_mpc", binary(distance_mpc=INF)),
    ("compute_snr", "inclination", binary(inclination=120.0)),
    ("compute_snr", "tdi", dict(BINARY, tdi={"x": 1})),
    ("compute_snr", "observation_years", dict(BINARY, observation_years="4")),
    ("compute_snr", "f_min_hz", dict(BINARY, f_min_hz=NAN)),
    ("compute_snr", "f_max_hz", dict(BINARY, f_max_hz=INF)),
    # spin vectors (issue 32): three finite components, |chi| <= 1, given once
    ("compute_snr", "chi1", dict(binary(chi1z=None), chi1=(0.4, 0.1))),
    ("compute_snr", "chi1", dict(binary(chi1z=None), chi1=(NAN, 0.0, 0.1))),
    ("compute_snr", "chi1", dict(binary(chi1z=None), chi1="0.4")),
    ("compute_snr", "chi2", dict(binary(chi2z=None), chi2=(0.9, 0.9, 0.0), model="SEOBNRv5PHM")),
    ("compute_snr", "chi1", dict(BINARY, chi1=(0.1, 0.0, 0.4))),
    # the memory of any mode set
    ("memory_modes", "modes", dict(times=np.arange(8.0), modes={(2, 2): np.ones(7)})),
    ("memory_modes", "modes", dict(times=np.arange(8.0), modes=[np.ones(8)])),
    ("memory_modes", "modes", dict(times=np.arange(8.0), modes={(2, 2): np.full(8, NAN)})),
    ("memory_modes", "modes", dict(times=np.arange(8.0), modes={(2, 3): np.ones(8)})),
    ("memory_modes", "times", dict(times=[[0.0, 1.0]], modes={(2, 2): np.ones(2)})),
    ("memory_modes", "ell_max", dict(times=np.arange(8.0), modes={(2, 2): np.ones(8)}, ell_max=4.5)),
    ("memory_modes", "terms", dict(times=np.arange(8.0), modes={(2, 2): np.ones(8)}, terms="spin")),
    # --- fisher_matrix ---
    ("fisher_matrix", "mass_msun", binary(mass_msun="1e6")),
    ("fisher_matrix", "q", binary(q=[[1.5]])),
    ("fisher_matrix", "chi1z", binary(chi1z=NAN)),
    ("fisher_matrix", "dec", binary(dec=45.0)),
    ("fisher_matrix", "max_condition", dict(BINARY, max_condition=NAN)),
    ("fisher_matrix", "steps", dict(BINARY, steps={"q": NAN})),
    ("fisher_matrix", "fix", dict(BINARY, fix=["no_such_parameter"])),
    ("fisher_matrix", "observation_years", dict(BINARY, observation_years=INF)),
    # --- run_fisher ---
    ("run_fisher", "mass_msun", binary(mass_msun="1e6")),
    ("run_fisher", "psi", binary(psi=NAN)),
    ("run_fisher", "q", binary(q=[1.5, 2.0])),
    ("run_fisher", "n_cycles", dict(BINARY, n_cycles=NAN)),
    ("run_fisher", "n_cycles", dict(BINARY, n_cycles="10")),
    ("run_fisher", "model", dict(BINARY, model={"x": 1})),
    ("run_fisher", "inclination", binary(inclination=90.0)),
    # --- run_noise_study ---
    ("run_noise_study", "mass_msun", binary(mass_msun="1e6")),
    ("run_noise_study", "distance_mpc", binary(distance_mpc=NAN)),
    ("run_noise_study", "chi2z", binary(chi2z=[[0.1, 0.2]])),
    ("run_noise_study", "realisations", dict(BINARY, realisations="5000")),
    ("run_noise_study", "realisations", dict(BINARY, realisations=NAN)),
    ("run_noise_study", "seed", dict(BINARY, seed=NAN)),
    ("run_noise_study", "distances_mpc", dict(BINARY, distances_mpc=[1e4, NAN])),
    ("run_noise_study", "distances_mpc", dict(BINARY, distances_mpc="1e4")),
    ("run_noise_study", "n_cycles", dict(BINARY, n_cycles=INF)),
    ("run_noise_study", "inclination", binary(inclination=60.0)),
    # --- snr_from_grid (the shipped grid) ---
    ("snr_from_grid", "q", dict(binary(mass_msun=[1e6, 2e6], q=[1.5, 2.0, 3.0]), grid="default")),
    ("snr_from_grid", "mass_msun", dict(binary(mass_msun="1e6"), grid="default")),
    ("snr_from_grid", "q", dict(binary(q=[[1.5, 2.0], [3.0]]), grid="default")),
    ("snr_from_grid", "distance_mpc", dict(binary(distance_mpc=NAN), grid="default")),
    ("snr_from_grid", "t_c", dict(binary(t_c=INF), grid="default")),
    ("snr_from_grid", "inclination", dict(binary(inclination=120.0), grid="default")),
    ("snr_from_grid", "grid", dict(BINARY, grid={"name": "default"})),
    ("snr_from_grid", "mass_frame", dict(BINARY, grid="default", mass_frame={"x": 1})),
    # --- the grids ---
    ("load_grid", "spec", dict(spec={"name": "default"})),
    ("load_grid", "spec", dict(spec=3.5)),
    ("resolve_grid", "spec", dict(spec={"name": "default"})),
    ("resolve_grid", "spec", dict(spec=NAN)),
    ("grid_config", "mass_points", dict(mass_points="10")),
    ("grid_config", "mass_points", dict(mass_points=NAN)),
    ("grid_config", "q_points", dict(q_points=[[3]])),
    ("grid_config", "observation_years", dict(observation_years=NAN)),
    ("grid_config", "acc_scale", dict(acc_scale=INF)),
    ("grid_config", "waveform", dict(waveform={"x": 1})),
    ("build_grid_file", "out", dict(out={"x": 1})),
    ("build_grid_file", "mass_points", dict(out="unused.parquet", mass_points=NAN)),
    ("build_grid_file", "observation_years", dict(out="unused.parquet", observation_years="4")),
    ("build_named_grid", "name", dict(name={"x": 1})),
    ("build_named_grid", "name", dict(name=NAN)),
    ("register_grid", "name", dict(name={"x": 1}, config="unused.toml")),
    ("register_grid", "config", dict(name="mine", config=NAN)),
    ("validate_grid", "points", dict(points="500")),
    ("validate_grid", "points", dict(points=NAN)),
    ("validate_grid", "points", dict(points=[[500]])),
    ("validate_grid", "seed", dict(seed=NAN)),
    ("validate_grid", "grid", dict(grid={"name": "default"})),
    ("run_compile", "grid", dict(grid={"name": "default"})),
    ("list_grids", "verify", dict(verify="no")),
    # --- populations and forecasts ---
    ("load_models", "root", dict(root={"x": 1})),
    ("load_models", "names", dict(names=[1, 2])),
    ("load_models", "columns", dict(columns=NAN)),
    ("run_forecasts", "years", dict(years=[4, NAN])),
    ("run_forecasts", "years", dict(years=[[4]])),
    ("run_forecasts", "years", dict(years="4")),
    ("run_forecasts", "universes", dict(universes="1000")),
    ("run_forecasts", "universes", dict(universes=NAN)),
    ("run_forecasts", "seed", dict(seed=NAN)),
    ("run_forecasts", "orderings", dict(orderings=[[500]])),
    ("run_forecasts", "duty_cycle", dict(duty_cycle=NAN)),
    ("run_forecasts", "duty_cycle", dict(duty_cycle=90.0)),
    ("run_forecasts", "bf_noise", dict(bf_noise={"x": 1})),
    ("run_forecasts", "grid", dict(grid={"name": "default"})),
    ("run_forecasts", "chunk", dict(chunk=NAN)),
    ("run_forecasts", "chunk", dict(chunk="50000")),
    ("run_forecasts", "chunk", dict(chunk=[[1000]])),
    ("run_forecasts", "chunk", dict(chunk=0)),
    ("estimate_forecast", "years", dict(years=[4, NAN])),
    ("estimate_forecast", "years", dict(years=[[4]])),
    ("estimate_forecast", "years", dict(years=[1000])),
    ("estimate_forecast", "universes", dict(universes="1000")),
    ("estimate_forecast", "universes", dict(universes=NAN)),
    ("estimate_forecast", "universes", dict(universes=10 ** 9)),
    ("estimate_forecast", "grid", dict(grid={"name": "default"})),
    ("estimate_forecast", "catalog", dict(catalog=NAN)),
    ("estimate_forecast", "chunk", dict(chunk=NAN)),
    ("estimate_forecast", "chunk", dict(chunk=2.5)),
    ("run_systematics", "grids", dict(grids={"name": "default"})),
    ("run_systematics", "years", dict(grids=["default"], years=[INF])),
    ("run_systematics", "universes", dict(grids=["default"], universes="1000")),
    ("run_systematics", "chunk", dict(grids=["default"], chunk=NAN)),
    ("run_precision", "events", dict(model=None, events=NAN)),
    ("run_precision", "years", dict(model=None, years="4")),
    ("run_precision", "universes", dict(model=None, universes=[[10]])),
    ("run_precision", "model", dict(model="no-such-model")),
    ("run_precession", "tilts", dict(models=None, tilts={"x": 1})),
    ("run_precession", "tilts", dict(models=None, model="SEOBNRv5HM", tilts="isotropic")),
    ("run_precession", "model", dict(models=None, model="no-such-model")),
    ("run_precession", "years", dict(models=None, tilts="aligned", model="SEOBNRv5HM", years="4")),
    ("run_precession", "universes", dict(models=None, tilts="aligned", model="SEOBNRv5HM", universes=[[10]])),
    ("run_precession", "threshold", dict(models=None, tilts="aligned", model="SEOBNRv5HM", threshold=NAN)),
    ("run_precession", "orientations", dict(models=None, tilts="aligned", model="SEOBNRv5HM", orientations=INF)),
    ("run_precession", "models", dict(models="heavy-short-sn", tilts="aligned", model="SEOBNRv5HM")),
    ("run_synth_catalogs", "years", dict(years=NAN)),
    ("run_synth_catalogs", "years", dict(years="3")),
    ("run_synth_catalogs", "seed", dict(seed=NAN)),
    ("run_synth_catalogs", "names", dict(names=[{"x": 1}])),
    # --- maps, thresholds, the report ---
    ("run_waterfall", "y_axis", dict(y_axis={"x": 1})),
    ("run_waterfall", "points", dict(points=(NAN, 36))),
    ("run_waterfall", "points", dict(points=("61", 36))),
    ("run_waterfall", "points", dict(points=(61,))),
    ("run_waterfall", "fixed", dict(fixed={"q": NAN})),
    ("run_waterfall", "fixed", dict(fixed={"inclination": "pi/3"})),
    ("run_waterfall", "bf_noise", dict(bf_noise={"x": 1})),
    ("run_thresholds", "bf_noise", dict(bf_noise={"x": 1})),
    ("run_thresholds", "bf_noise", dict(bf_noise=NAN)),
    ("run_report", "out_dir", dict(out_dir={"x": 1})),
    ("run_report", "years", dict(out_dir="unused", years=[NAN])),
    ("run_report", "universes", dict(out_dir="unused", universes="1000")),
    ("run_report", "points", dict(out_dir="unused", points=(NAN, 36))),
    ("run_report", "realisations", dict(out_dir="unused", realisations=NAN)),
]

#: The exported names called above.
CALLED = {name for name, _, _ in CASES}


def test_every_exported_function_is_misused_here():
    """A new export must get its cases here (or be listed as a result)."""
    assert set(mf._API) - RESULTS - CALLED == {"SNRGrid", "PopulationModel"}  # built by load_grid, load_models


def names_parameter(error, parameter):
    return parameter in error.parameters or f"`{parameter}`" in str(error) or f"`{parameter}=" in str(error)


def _timeout(signum, frame):
    raise TimeoutError("the call ran instead of refusing its arguments")


@pytest.mark.parametrize("function, parameter, keywords", CASES,
                         ids=[f"{f}-{p}-{i}" for i, (f, p, _) in enumerate(CASES)])
def test_misuse_is_an_input_error_naming_the_parameter(function, parameter, keywords, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing a case might write lands in the tree
    previous = signal.signal(signal.SIGALRM, _timeout)
    signal.alarm(20)
    try:
        with pytest.raises(InputError) as caught:
            getattr(mf, function)(**keywords)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert names_parameter(caught.value, parameter), (
        f"{function}: {type(caught.value).__name__}: {caught.value} (parameter={caught.value.parameter!r}) "
        f"does not name `{parameter}`")
