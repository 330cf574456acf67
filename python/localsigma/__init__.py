"""localsigma: the local Beckmann roughness sigma of a BSDF at (wi, wo), on NumPy arrays.

The C++ library (include/localsigma/) does the work; this package gives it NumPy's calling
conventions. docs/python.md documents every function with runnable examples.

Conventions (docs/conventions.md): directions are in the shading frame (normal +z), both point
away from the surface, and need not be unit length (they are normalised). Arrays of directions
have a last axis of length 3 and broadcast against each other as NumPy arrays do; float64,
float32 and integer arrays are accepted (computed in float64, results are float64).
"""

import enum as _enum
import json as _json
import math as _math

import numpy as _np

from . import _core

__all__ = [
    "Material",
    "LocalSigmaResult",
    "GlobalSigmaResult",
    "Status",
    "VertexClass",
    "InverseFailure",
    "material",
    "half_vector_slope",
    "outgoing_from_slope",
    "step_from_sigma",
    "log_proposal_density",
    "log_proposal_ratio",
]

#: The estimator's status per row, with the names and order of localsigma::Status in C++.
Status = _enum.IntEnum("Status", [(name, code) for code, name in enumerate(_core.status_names())])
Status.__doc__ = "localsigma::Status (sigma/options.hpp): ok, clamped_min, ..., as in C++."

#: What step_from_sigma makes of a vertex (localsigma::hslt::VertexClass).
VertexClass = _enum.IntEnum("VertexClass", [(name, code) for code, name in enumerate(_core.vertex_class_names)])

#: Why outgoing_from_slope failed on a row (localsigma::hslt::InverseFailure).
InverseFailure = _enum.IntEnum(
    "InverseFailure", [(name, code) for code, name in enumerate(_core.inverse_failure_names)]
)

_CHANNELS = {"luminance": tuple(_core.luminance), "r": (1.0, 0.0, 0.0), "g": (0.0, 1.0, 0.0), "b": (0.0, 0.0, 1.0)}


def _weights(channel):
    """RGB -> scalar weights from 'luminance', 'r', 'g', 'b' or three numbers."""
    if isinstance(channel, str):
        if channel not in _CHANNELS:
            raise ValueError(f"channel: unknown channel {channel!r} (luminance, r, g, b, or three weights)")
        return _CHANNELS[channel]
    try:
        w = tuple(float(x) for x in channel)
    except TypeError:
        raise TypeError("channel: expected 'luminance', 'r', 'g', 'b' or three numbers") from None
    if len(w) != 3:
        raise ValueError("channel: expected three weights")
    return w


def _as_float_array(a, name):
    """a as a float64 array; TypeError for what is not real numbers."""
    arr = _np.asarray(a)
    if arr.dtype == _np.float64:
        return arr
    if arr.dtype.kind not in "fiub":
        raise TypeError(f"{name}: expected real numbers (float64, float32 or integers), got dtype {arr.dtype}")
    return arr.astype(_np.float64)


def _broadcast(arrays, dims, names):
    """Broadcast arrays whose trailing axis has the given lengths (0: scalars) against each other.

    Returns the common leading shape and each array flattened to C-contiguous (M, d) or (M,)."""
    lead = []
    for a, d, name in zip(arrays, dims, names):
        if d:
            if a.ndim == 0 or a.shape[-1] != d:
                raise ValueError(f"{name}: expected an array whose last axis has length {d}, got shape {a.shape}")
            lead.append(a.shape[:-1])
        else:
            lead.append(a.shape)
    try:
        shape = _np.broadcast_shapes(*lead)
    except ValueError:
        raise ValueError(
            "the arrays do not broadcast: " + ", ".join(f"{n} {s}" for n, s in zip(names, lead))
        ) from None
    m = _math.prod(shape)
    flat = []
    for a, d in zip(arrays, dims):
        full = shape + ((d,) if d else ())
        b = _np.broadcast_to(a, full) if a.shape != full else a
        flat.append(_np.ascontiguousarray(b.reshape((m, d) if d else (m,))))
    return shape, flat


def _pair(wi, wo, second=("wo", 3)):
    a = _as_float_array(wi, "wi")
    b = _as_float_array(wo, second[0])
    return _broadcast([a, b], [3, second[1]], ["wi", second[0]])


class LocalSigmaResult:
    """local_sigma per configuration; every field an array of the broadcast shape.

    sigma      the local Beckmann roughness (clamped to [sigma_min, sigma_max]; sigma_max where
               status is not ok / clamped_*)
    sigma2_raw the unclamped estimate (may be <= 0 or inf, never NaN)
    k, ln_k    the amplitude of the local Gaussian k*exp(-t^2/sigma^2) in the chosen measure
    t          tan(theta_h) of the configuration
    status     localsigma.Status codes (uint8); compare with Status.ok etc.
    method     the method used (a string, the same for every row)
    """

    __slots__ = ("sigma", "sigma2_raw", "k", "ln_k", "t", "status", "method")

    def __init__(self, shape, sigma, sigma2_raw, k, ln_k, t, status, method):
        self.sigma = sigma.reshape(shape)
        self.sigma2_raw = sigma2_raw.reshape(shape)
        self.k = k.reshape(shape)
        self.ln_k = ln_k.reshape(shape)
        self.t = t.reshape(shape)
        self.status = status.reshape(shape)
        self.method = method

    @property
    def ok(self):
        """True where sigma came from the local fit (status ok, clamped_min or clamped_max)."""
        return self.status <= Status.clamped_max

    @property
    def status_names(self):
        """The status of every row as a string array (names as in C++)."""
        return _np.array([s.name for s in Status])[self.status]

    def __repr__(self):
        return f"LocalSigmaResult(shape={self.sigma.shape}, method={self.method!r})"


class GlobalSigmaResult:
    """One sigma for the whole material (sigma/global.hpp): sigma, ln_k, status, samples_used."""

    __slots__ = ("sigma", "ln_k", "status", "samples_used", "fit")

    def __init__(self, sigma, ln_k, status, samples_used, fit):
        self.sigma, self.ln_k, self.status, self.samples_used, self.fit = (
            sigma,
            ln_k,
            Status(status),
            samples_used,
            fit,
        )

    def __float__(self):
        return float(self.sigma)

    def __repr__(self):
        return f"GlobalSigmaResult(sigma={self.sigma!r}, status={self.status.name}, fit={self.fit!r})"


class Material:
    """A material built from a description (docs/materials.md); make one with localsigma.material."""

    __slots__ = ("_m",)

    def __init__(self, core):
        self._m = core

    @property
    def description(self):
        """The JSON text the material was built from."""
        return self._m.description

    @property
    def transmits(self):
        """True for a rough dielectric (wo may lie below the surface: transmission)."""
        return self._m.transmits()

    def eval(self, wi, wo):
        """f(wi, wo), RGB, without the cosine: an array of shape broadcast(wi, wo) + (3,).

        Rows where wi or wo has a NaN/inf component or zero length are NaN; below the horizon a
        reflection model gives 0."""
        shape, (a, b) = _pair(wi, wo)
        return _core.eval(self._m, a, b).reshape(shape + (3,))

    def local_sigma(
        self,
        wi,
        wo,
        method="best",
        slice="difference",
        measure="slope",
        sigma_min=1e-5,
        sigma_max=100.0,
        channel="luminance",
    ):
        """The local Beckmann roughness at every (wi, wo); a LocalSigmaResult.

        method: 'best' (the model's best: analytic for every built-in model), 'analytic',
        'dual', 'finite_difference'. slice: 'difference' or 'incident'. measure: 'slope'
        (f*cos^4(theta_h); a Beckmann NDF gives sigma = alpha) or 'bsdf'. Invalid directions
        give a status per row (Status.invalid_direction, Status.below_horizon), not an error."""
        shape, (a, b) = _pair(wi, wo)
        r = _core.local_sigma(self._m, a, b, method, slice, measure, sigma_min, sigma_max, _weights(channel))
        return LocalSigmaResult(shape, *r)

    def global_sigma(
        self,
        fit="least_squares",
        measure="slope",
        theta_d=0.0,
        t_max=3.0,
        samples=512,
        azimuths=64,
        sigma_min=1e-5,
        sigma_max=100.0,
        channel="luminance",
    ):
        """One sigma for the material (docs/math.md section 6): 'least_squares' (a Gaussian fitted
        to the lobe at theta_d) or 'ndf_moment' (the second slope moment of the extracted NDF)."""
        r = _core.global_sigma(
            self._m, fit, measure, theta_d, t_max, samples, azimuths, sigma_min, sigma_max, _weights(channel)
        )
        return GlobalSigmaResult(*r, fit)

    def lobe_roughness(self, wi, wo, diffuse=1000.0, table_sigma=None, channel="luminance"):
        """The nominal roughness of the lobe responsible for f(wi, wo) (sigma/lobe.hpp): an array
        of the broadcast shape; NaN where a direction is NaN/inf or of zero length."""
        shape, (a, b) = _pair(wi, wo)
        ts = _math.nan if table_sigma is None else float(table_sigma)
        return _core.lobe_roughness(self._m, a, b, float(diffuse), ts, _weights(channel)).reshape(shape)

    def __repr__(self):
        d = self.description
        return f"localsigma.material({d if len(d) <= 60 else d[:57] + '...'})"


def material(desc):
    """Build a material from a description: a dict or a JSON string (docs/materials.md).

    MERL tables are named by path ({"type": "merl", "path": "nickel.binary"}), relative to the
    current directory. A malformed description or a bad MERL file raises ValueError with the
    library's message, which starts with the JSON path of the problem."""
    if isinstance(desc, dict):
        try:
            text = _json.dumps(desc, allow_nan=True)
        except (TypeError, ValueError) as e:
            raise TypeError(f"material: the description is not JSON data: {e}") from None
    elif isinstance(desc, (str, bytes)):
        text = desc.decode("utf-8") if isinstance(desc, bytes) else desc
    else:
        raise TypeError(f"material: expected a dict or a JSON string, got {type(desc).__name__}")
    return Material(_core.Material(text))


def half_vector_slope(wi, wo, eta=None):
    """Slope-space half vectors h = (m_x, m_y)/m_z of m = normalize(wi + eta*wo) (hslt/half_vector_space.hpp).

    eta None: reflection (eta = 1); a number: refraction with relative index eta_o/eta_i.
    Returns (h, ok): h of shape broadcast + (2,), NaN where ok is False."""
    shape, (a, b) = _pair(wi, wo)
    h, ok = _core.half_vector_slope(a, b, None if eta is None else float(eta))
    return h.reshape(shape + (2,)), ok.reshape(shape)


def outgoing_from_slope(wi, h, eta=None):
    """The direction wo whose half vector with wi has slope h (the inverse of half_vector_slope).

    Returns (wo, failure): wo of shape broadcast + (3,), NaN where failure != InverseFailure.none."""
    shape, (a, b) = _pair(wi, h, second=("h", 2))
    wo, failure = _core.outgoing_from_slope(a, b, None if eta is None else float(eta))
    return wo.reshape(shape + (3,)), failure.reshape(shape)


def step_from_sigma(
    sigma,
    c=_core.default_step_c,
    scale=1.0,
    s_min=_core.default_s_min,
    s_max=_core.default_s_max,
    sigma_specular=_core.default_sigma_specular,
    sigma_diffuse=_core.default_sigma_diffuse,
):
    """HSLT step sizes from sigma (hslt/step_size.hpp): s = clamp(scale*c*sigma, s_min, s_max),
    c = sqrt(2/pi); 0 at or below sigma_specular, s_max at or above sigma_diffuse (and for NaN).
    Returns (s, kind) with kind localsigma.VertexClass codes."""
    shape, (sig,) = _broadcast([_as_float_array(sigma, "sigma")], [0], ["sigma"])
    s, kind = _core.step_from_sigma(sig, c, scale, s_min, s_max, sigma_specular, sigma_diffuse)
    return s.reshape(shape), kind.reshape(shape)


def log_proposal_density(to, frm, s):
    """ln q(to | frm; s) of the isotropic Gaussian step of standard deviation s per slope axis:
    -|to - frm|^2/(2 s^2) - ln(2 pi s^2); -inf for s <= 0 (hslt/proposal.hpp)."""
    arrays = [_as_float_array(to, "to"), _as_float_array(frm, "frm"), _as_float_array(s, "s")]
    shape, flat = _broadcast(arrays, [2, 2, 0], ["to", "frm", "s"])
    return _core.log_proposal_density(*flat).reshape(shape)


def log_proposal_ratio(h_x, h_y, s_x, s_y):
    """ln[T(y -> x)/T(x -> y)] of a move x -> y whose step is s_x at x and s_y at y: add it to
    ln f(y) - ln f(x) for the Metropolis-Hastings acceptance of a state-dependent step."""
    arrays = [_as_float_array(a, n) for a, n in ((h_x, "h_x"), (h_y, "h_y"), (s_x, "s_x"), (s_y, "s_y"))]
    shape, flat = _broadcast(arrays, [2, 2, 0, 0], ["h_x", "h_y", "s_x", "s_y"])
    return _core.log_proposal_ratio(*flat).reshape(shape)
