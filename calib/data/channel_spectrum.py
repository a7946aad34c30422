"""What ``calib data spectrum`` reports of one channel: its Hann amplitude spectrum and peaks, the
resonances of the rod force -> acceleration FRF, and spectrum and spectrogram plots."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from calib.data.dataset import RigDataset

_ACCELERATIONS = {f"{s}{a}" for s in ("a1", "a2", "a3", "a4", "a5", "a6", "a7", "a8") for a in "xyz"}
_PLOT_UNITS = {"acceleration": "m/s²", "force": "N", "pressure": "Pa", "position": "m"}


@dataclass(frozen=True)
class ChannelSpectrum:
    """spectrum : :class:`signals.spectra` amplitude spectrum of the windowed (band-passed) channel;
    peaks : its largest peaks up to ``f_max``; frf : the rod-force FRF resonances
    (:func:`calib.data.frf.frf_resonances`) when the dataset has F, a1..a8 and >= 1 s, else None;
    plots : PNG paths written."""

    channel: str
    spectrum: object
    peaks: tuple
    frf: object | None
    plots: tuple = ()

    def to_dict(self) -> dict:
        """The ``calib data spectrum --json`` document (SI values)."""
        return {"channel": self.channel, "unit": "SI", "resolution_hz": self.spectrum.resolution_hz,
                "peaks": [{"frequency_hz": p.frequency_hz, "amplitude_si": p.amplitude} for p in self.peaks],
                "plots": list(self.plots),
                "resonances_from_rod_force_frf": None if self.frf is None else {
                    "resolution_hz": self.frf.resolution_hz,
                    "frequencies_hz": [p.frequency_hz for p in self.frf.peaks],
                    "note": "H1 FRF rod force F -> a1..a8: peaks at resonances, not at stick-slip harmonics"}}


def channel_spectrum(ds: RigDataset, channel: str, *, t_start: float | None = None, t_end: float | None = None,
                     f_max: float = 200.0, band_pass: bool = True, plot_dir=None) -> ChannelSpectrum:
    """Spectrum of ``channel`` over [``t_start``, ``t_end``] s (default the record), band-passed to
    20 Hz .. min(4 kHz, 0.45 fs) unless ``band_pass`` is False, peaks up to ``f_max`` Hz; with
    ``plot_dir`` (created if needed) the spectrum and spectrogram PNGs."""
    from calib.data.processing import time_window
    from signals.spectra import amplitude_spectrum, bandpass, spectral_peaks

    x = ds.column(channel)[time_window(ds, t_start, t_end)]
    if band_pass:
        x = bandpass(x, ds.sample_rate, high_hz=min(4000.0, 0.45 * ds.sample_rate))
    sp = amplitude_spectrum(x, ds.sample_rate, channels=(channel,))
    peaks = spectral_peaks(sp.frequency_hz, sp.amplitude[:, 0], n=8, f_min=sp.resolution_hz, f_max=f_max)
    frf = None
    if "F" in ds.channel_names and _ACCELERATIONS <= set(ds.channel_names) and ds.duration >= 1.0:
        from calib.data.frf import frf_resonances

        frf = frf_resonances(ds, segment_s=min(2.6, 0.5 * ds.duration), f_max=f_max, t_start=t_start, t_end=t_end)
    plots = []
    if plot_dir:
        from calib.data.plots import plot_spectrogram, plot_spectrum
        from signals.spectra import spectrogram

        d = Path(plot_dir)
        d.mkdir(parents=True, exist_ok=True)
        plots.append(str(plot_spectrum(sp, d / f"spectrum_{channel}.png", f_max=f_max, peaks=peaks,
                                       unit=_PLOT_UNITS[ds.info(channel).quantity])))
        seg = min(1.0, 0.25 * x.size / ds.sample_rate)
        plots.append(str(plot_spectrogram(spectrogram(x, ds.sample_rate, segment_s=seg),
                                          d / f"spectrogram_{channel}.png", f_max=f_max,
                                          title=f"{channel}, Hann {seg:.3g} s segments")))
    return ChannelSpectrum(channel, sp, tuple(peaks), frf, tuple(plots))
