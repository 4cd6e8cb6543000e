"""Channel transfer functions of a parameterised vehicle and their parameter derivatives: the
model-spectrum kernel of :func:`estimators.oma.update_model`.

The matrices are linear in the scale factors s_j of parameter sets
(:func:`railenv.vehicles.parameter_groups.group_matrices`): M(s) = Σ_j s_j M_j, and so on. At
each line the channels' transfer from the rails is

    H(ω; s) = g(ω) [C Z(ω)⁻¹ T(ω) + E],   Z = K − ω²M + jωC_d,   T = T2 + jωT1,

with g = −ω² for accelerometers (1 for displacements), C and E the channels' observation rows.
Z⁻¹ is evaluated in modal form (one eigen-decomposition of the state matrix per s, then every
line is a diagonal solve). With θ_j = ln s_j,

    ∂H/∂θ_j = g s_j C Z⁻¹ (T_j − Z_j Z⁻¹T)

(for an additive coefficient, an offset θ_j = s_j, the factor s_j is 1),

and each part Z_j = K_j − ω²M_j + jωC_j is stored as a low-rank factorisation V_j D_j(ω) V_jᵀ
(rank 1 for one spring, damper, mass or inertia): the derivatives of every parameter then cost
about as much as one extra solve, whatever their number.
"""

from __future__ import annotations

import numpy as np

#: Relative eigenvalue below which a part's factor is dropped (exact zeros of rank-1 parts).
_RANK_TOLERANCE = 1e-10


def _factor(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vectors (n, r), values (r,)) with matrix = V diag(values) Vᵀ (symmetric parts)."""
    values, vectors = np.linalg.eigh(0.5 * (matrix + matrix.T))
    keep = np.abs(values) > _RANK_TOLERANCE * max(np.abs(values).max(), 1e-300)
    return vectors[:, keep], values[keep]


class VehicleResponse:
    """H(ω; s) and ∂H/∂θ of the channels on fixed lines.

    Parameters
    ----------
    split : GroupMatrices
        The vehicle's matrices split per parameter set.
    fitted : sequence of int
        Indices of the sets whose θ the derivatives are taken for.
    observation, rail_observation : ndarray, shapes (n_ch, n_dof), (n_ch, n_contacts)
        C and E of y = C q + E r.
    f_hz : ndarray, shape (n_f,)
    quantity : {"displacement", "acceleration"}
    """

    def __init__(self, split, fitted, observation: np.ndarray, rail_observation: np.ndarray,
                 f_hz: np.ndarray, quantity: str = "acceleration") -> None:
        self.split = split
        self.fitted = np.asarray(fitted, dtype=int)
        self.c = np.asarray(observation, dtype=float)
        self.e = np.asarray(rail_observation, dtype=float)
        self.f_hz = np.asarray(f_hz, dtype=float)
        w = 2 * np.pi * self.f_hz
        self.jw = 1j * w
        self.gain = -(w**2) if quantity == "acceleration" else np.ones_like(w)
        self.n_dof = split.mass.shape[1]
        parts = (split.mass, split.damping, split.stiffness, split.rail_velocity_gain,
                 split.rail_displacement_gain)
        self._flat = np.concatenate([p.reshape(p.shape[0], -1) for p in parts], axis=1)
        self._bounds = np.cumsum([0] + [p[0].size for p in parts])
        self._shapes = [p.shape[1:] for p in parts]
        # low-rank factors of the fitted parts: columns, their kind (K, M, C) and owner
        vectors, values, kinds, owners = [], [], [], []
        for j, g in enumerate(self.fitted):
            for kind, part in (("K", split.stiffness[g]), ("M", split.mass[g]),
                               ("C", split.damping[g])):
                if not np.any(part):
                    continue
                v, lam = _factor(part)
                vectors.append(v)
                values.extend(lam)
                kinds.extend([kind] * lam.size)
                owners.extend([j] * lam.size)
        self._v = np.concatenate(vectors, axis=1) if vectors else np.zeros((self.n_dof, 0))
        lam = np.array(values)
        kinds = np.array(kinds)
        # D_r(ω): λ_r, −ω²λ_r or jωλ_r
        self._d = np.where(kinds[None, :] == "K", 1.0 + 0j,
                           np.where(kinds[None, :] == "M", -(w**2)[:, None] + 0j,
                                    self.jw[:, None])) * lam[None, :] if lam.size else \
            np.zeros((w.size, 0), complex)
        self._owners = np.array(owners, dtype=int)
        self._runs = owner_runs(self._owners, self.fitted.size)
        self._rail_parts = [(j, split.rail_displacement_gain[g], split.rail_velocity_gain[g])
                            for j, g in enumerate(self.fitted)
                            if np.any(split.rail_displacement_gain[g])
                            or np.any(split.rail_velocity_gain[g])]

    def matrices(self, scales: np.ndarray) -> tuple[np.ndarray, ...]:
        """(M, C, K, T1, T2) at scale factors ``scales`` (one per set)."""
        values = np.asarray(scales, dtype=float) @ self._flat
        return tuple(values[a:b].reshape(shape) for a, b, shape in
                     zip(self._bounds[:-1], self._bounds[1:], self._shapes, strict=True))

    def transfer(self, scales: np.ndarray, derivatives: bool = False,
                 chain: np.ndarray | None = None):
        """(H, ∂H/∂θ): H of shape (n_f, n_ch, n_c); ∂H/∂θ a :class:`TransferDerivative`, or
        None without ``derivatives``. ``scales`` are the coefficients of every set; ``chain``
        (n_fitted,) is ∂coefficient/∂θ of the fitted ones (default the coefficients
        themselves: θ = ln s)."""
        n = self.n_dof
        m, cc, k, t1, t2 = self.matrices(scales)
        m_inv = np.linalg.inv(m)
        state = np.block([[np.zeros((n, n)), np.eye(n)], [-m_inv @ k, -m_inv @ cc]])
        lam, vec = np.linalg.eig(state)
        vec_inv = np.linalg.inv(vec)
        resolvent = 1.0 / (self.jw[:, None] - lam[None, :])  # (n_f, 2n)
        left = vec_inv[:, n:] @ m_inv  # (2n, n): Z⁻¹ = vec[:n] diag(resolvent) left
        p2, p1 = left @ t2, left @ t1
        modal_input = p2[None] + self.jw[:, None, None] * p1[None]  # (n_f, 2n, n_c)
        h_q = (vec[None, :n, :] * resolvent[:, None, :]) @ modal_input  # (n_f, n, n_c)
        h = self.gain[:, None, None] * (self.c @ h_q + self.e[None])
        if not derivatives:
            return h, None
        c_alpha = ((self.c @ vec[:n])[None] * resolvent[:, None, :]) @ left  # (n_f, n_ch, n)
        s = np.asarray(scales, dtype=float)[self.fitted] if chain is None else \
            np.asarray(chain, dtype=float)
        owner_gain = s[self._owners][None, :] * self.gain[:, None]  # (n_f, R)
        # column r of Z_j: −g s_j (C Z⁻¹ v_r) d_r(ω) (v_rᵀ Z⁻¹ T)
        outer_left = -(c_alpha @ self._v) * (self._d * owner_gain)[:, None, :]  # (n_f, n_ch, R)
        outer_right = np.einsum("nr,fnc->frc", self._v, h_q)  # (n_f, R, n_c)
        dense = {j: (s[j] * self.gain)[:, None, None]
                 * (c_alpha @ (t2_j[None] + self.jw[:, None, None] * t1_j[None]))
                 for j, t2_j, t1_j in self._rail_parts}
        return h, TransferDerivative(outer_left, outer_right, self._owners, self.fitted.size,
                                     dense, self._runs)


class TransferDerivative:
    """∂H/∂θ_j = Σ_{r owned by j} left[:, :, r] ⊗ right[:, r, :] + dense[j] (the rail parts of
    sets acting on the rails): rank one per factor column and line, so products with it cost
    O(n_ch + n_c) per column instead of O(n_ch · n_c)."""

    def __init__(self, left: np.ndarray, right: np.ndarray, owners: np.ndarray, n_fitted: int,
                 dense: dict, runs: tuple | None = None) -> None:
        self.left, self.right, self.owners, self.n_fitted = left, right, owners, n_fitted
        self.dense = dense
        self.one_to_one, self._runs = owner_runs(owners, n_fitted) if runs is None else runs

    def per_parameter(self, per_column: np.ndarray) -> np.ndarray:
        """Sum an array over factor columns (axis 0, length R) into parameters (n_fitted)."""
        if self.one_to_one:
            return per_column
        out = np.zeros((self.n_fitted, *per_column.shape[1:]), per_column.dtype)
        owned, starts = self._runs
        if owned.size:
            out[owned] = np.add.reduceat(per_column, starts, axis=0)
        return out

    def full(self) -> np.ndarray:
        """∂H/∂θ as an array (n_fitted, n_f, n_ch, n_c)."""
        per_column = np.einsum("fir,frc->rfic", self.left, self.right)
        out = self.per_parameter(per_column)
        for j, values in self.dense.items():
            out[j] = out[j] + values
        return out


def owner_runs(owners: np.ndarray, n_fitted: int) -> tuple:
    """(one to one, (parameters that own columns, the start of each one's run)) of a factor
    column owner list; owners ascend (the columns are built parameter by parameter), so each
    parameter's columns are one contiguous run, summed by one reduceat pass."""
    owners = np.asarray(owners, dtype=int)
    one_to_one = bool(np.array_equal(owners, np.arange(n_fitted)))
    owned = np.flatnonzero(np.isin(np.arange(n_fitted), owners))
    return one_to_one, (owned, np.searchsorted(owners, owned))
