"""The README's Python examples run, in order, in one namespace (they build on each other)."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_readme_python_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 4
    namespace: dict = {}
    for i, block in enumerate(blocks):
        try:
            exec(compile(block, f"README block {i + 1}", "exec"), namespace)
        except Exception as error:  # pragma: no cover - the message names the block
            raise AssertionError(f"README block {i + 1} failed: {error!r}\n{block}") from error
    _check_values(namespace)


def _check_values(ns: dict) -> None:
    """What the README says its examples show."""
    from estimators.oma import select_modes
    from railenv.standards.en13848 import compare

    car = ns["car"]
    # the model-based smoother on the data-sheet-noise recording: D1 and D2 pass (measured
    # |H| 0.25 % and 1.1 %, γ² 0.9999 and 0.964); D3 has no track content beyond 100 m here
    kf = ns["kf_table"].set_index("band")
    assert kf.loc["D1", "pass"] and kf.loc["D2", "pass"]
    # one-call OMA on the 3-DOF chain: every mode within 1 % (measured 0.3 % SSI, 0.2 % pLSCF)
    chain_hz = np.sqrt(np.linalg.eigvalsh(ns["K"] / 100.0)) / (2 * np.pi)
    for estimate in (ns["estimate"], ns["plscf_estimate"]):
        assert estimate.n_modes == 3, estimate.message
        assert np.allclose(estimate.frequencies_hz, chain_hz, rtol=0.01)
    assert ns["h"].shape == (500, 17, 8)  # (n_f, n_dof, n_contacts) of the 17-DOF car
    # classic/correlated pLSCF on noisy Welch spectra: nothing stable, and the message says why
    nothing = select_modes(ns["stab"])
    assert nothing.n_modes == 0 and "none stable" in nothing.message
    # grey-box update (the truth is the nominal car, Z12 at half gain): body bounce, pitch
    # and roll within 2 % (measured 0.5, 1.2, 1.1 %)
    true_hz = car.modes().frequencies_hz[:3]
    found = ns["update"].modal.frequencies_hz
    for f in true_hz:
        assert np.min(np.abs(found - f)) / f < 0.02, (f, found)
    # axle-box integration: SNR 20 dB fails D1 on coherence; a data-sheet density passes D1, D2
    noisy = compare(ns["truth"], ns["profile"].rails["left"][ns["window"]], 0.25)
    quiet = compare(ns["truth"], ns["axle_box_profile"](ns["quiet"]).rails["left"][ns["window"]],
                    0.25).set_index("band")
    assert noisy.set_index("band").loc["D1", "coherence_mean"] < 0.97
    assert quiet.loc["D1", "pass"] and quiet.loc["D2", "pass"] and not quiet.loc["D3", "pass"]
    # the env example: a terminal reward equal to the named total, every term in [0, 1]
    terms = ns["info"]["score_terms"]
    assert ns["reward"] == terms["score"]
    assert all(0.0 <= terms[k] <= 1.0 for k in terms if k.startswith(("modal_", "track_")))
    # the learned example: training lowered the validation loss
    history = ns["model"].history
    assert history["best_validation_loss"] < history["validation_loss"][0]
