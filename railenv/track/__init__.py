"""Track irregularity: spectra, classes, L/R coherence, profile synthesis and wheel inputs."""

from railenv.track.coherence import (
    FULLY_COHERENT,
    INDEPENDENT,
    BogsjoCoherence,
    Coherence,
    ConstantCoherence,
    RationalCoherence,
)
from railenv.track.fitting import Classification, SpectrumFit, classify, fit
from railenv.track.input_psd import input_psd, input_structure, input_structure_parts
from railenv.track.profile import Profile, WheelInputs
from railenv.track.railway_spectra import FRA, GermanTrack
from railenv.track.spectra import (
    ISO8608,
    ISO_CLASSES,
    SUSSMAN_CLASSES,
    Bilinear,
    Sussman,
    TabulatedSpectrum,
    TrackSpectrum,
)
from railenv.track.synthesis import synthesize

__all__ = [
    "FRA",
    "FULLY_COHERENT",
    "INDEPENDENT",
    "ISO8608",
    "ISO_CLASSES",
    "SUSSMAN_CLASSES",
    "Bilinear",
    "BogsjoCoherence",
    "Classification",
    "Coherence",
    "ConstantCoherence",
    "GermanTrack",
    "Profile",
    "RationalCoherence",
    "SpectrumFit",
    "Sussman",
    "TabulatedSpectrum",
    "TrackSpectrum",
    "WheelInputs",
    "classify",
    "fit",
    "input_psd",
    "input_structure",
    "input_structure_parts",
    "synthesize",
]
