"""Reports plot spectra before and after for models that offer ``spectra(values)``."""
import numpy as np

from calib.report.data import model_spectra
from calib.report.figures import spectra_figure
from core.errors import EvaluationFailure


class _Spectral:
    def spectra(self, values):
        f = np.linspace(0, 400, 801)
        peak = 25.0 * values.get("scale", 1.0)  # a resonance that moves with the parameter
        return {"a1z": (f, 1.0 / (1.0 + ((f - peak) / 2.0) ** 2))}


class _Failing:
    def spectra(self, values):
        raise EvaluationFailure("no stick-slip of the disc in a 3 s run")


def test_spectra_figure_is_a_png_and_models_without_spectra_get_none():
    spectra, note = model_spectra(_Spectral(), {"nominal": {}, "calibrated": {"scale": 1.2}})
    assert spectra_figure(spectra).startswith(b"\x89PNG") and note is None
    assert model_spectra(object(), {"nominal": {}}) == (None, None)


def test_a_failed_spectrum_is_stated_not_a_crash():
    spectra, note = model_spectra(_Failing(), {"nominal": {}, "calibrated": {}})
    assert spectra is None and note == "spectra not computed: no stick-slip of the disc in a 3 s run"
