"""
Hill-type muscle force from the thick-wrap length and length rate (no ROS).

Curves (normalised by the optimal fibre length l_opt, the maximum contraction velocity
v_max l_opt and the maximum isometric force F_max) are those of

    De Groote, F., Kinney, A. L., Rao, A. V., Fregly, B. J. (2016). Evaluation of direct
    collocation optimal control problem formulations for solving the muscle redundancy
    problem. Annals of Biomedical Engineering 44(10), 2922-2936.

with the coefficients of their published code (the muscle redundancy solver's sources,
which have d3 = -0.374121508647863):
- active force-length: a sum of three Gaussians in l~ (``FL_COEFFS``); the published fit
  gives f_L(1) = 0.99943, not exactly 1;
- force-velocity: f_V(v~) = d1 ln((d2 v~ + d3) + sqrt((d2 v~ + d3)^2 + 1)) + d4, v~ > 0
  lengthening; the fit gives f_V(0) = 1.00212 and f_V(-1) = 0.0108;
- passive force-length, the exponential of

      Thelen, D. G. (2003). Adjustment of muscle mechanics model parameters to simulate
      dynamic contractions in older adults. J Biomech Eng 125(1), 70-77,

  f_PE = (exp(kPE (l~ - 1)/e0) - 1)/(exp(kPE) - 1), kPE = 4, e0 = 0.6, so f_PE(1 + e0) = 1,
  as De Groote et al. (2016) use it; it is zero below l~ = 1, where the expression would
  turn slightly negative. OpenSim's DeGrooteFregly2016Muscle uses a variant with an offset
  (exp(kPE (l~ - 1)/e0) - offset)/(exp(kPE) - offset), offset = exp(kPE (0.2 - 1)/e0),
  which is already positive between l~ = 0.2 and 1; it is not the one used here.

The tendon is rigid: the fibre, at pennation phi with constant width
l_M sin(phi) = l_opt sin(phi_opt), spans l_MT - l_TS along the tendon, and
F = F_max (a f_L f_V + f_PE) cos(phi).

Activation dynamics are first order, da/dt = (u - a)/tau with tau = tau_act (u > a) or
tau_deact (u <= a), using the time constants of De Groote et al. (15 ms, 60 ms). Their
activation-dependent scaling (0.5 + 1.5 a) of tau is left out so that tau is the time
constant of the step response; ``Activation.step`` integrates exactly for an excitation
held over the step.

Which lever the joint torque uses: tau = F r with r = -dl/dtheta, the velocity-level
moment arm (``Pose.dlength_dp``, Eq. 6.45), where l is the centerline length.

- The Hill model describes the muscle by one length, the centerline length l; its force F
  is the generalized force conjugate to l: the muscle does the work -F dl. The joint
  torque that does the same virtual work is tau dtheta = -F dl, so tau = F (-dl/dtheta).
  That is the convention of OpenSim (``computeMomentArm`` is -dl/dq of the path) and of
  the tendon-excursion measurements of moment arms in cadavers.
- Statics at the insertion gives another product: the tension T_I of the free segment
  B -> I, pulling I along -e_CB, times the line-of-action arm
  r_LoA = (I - J) x e_CB = -e_CB . dI/dtheta (``tracker.line_of_action_moment_arm``).
- Where the thickness varies along the strand or with the strain (the pull transmission of
  Eq. 6.44 is not 1, and stretching thins the strand by Eq. 6.54), the two arms differ:
  r/r_LoA is 0.78 (arm hanging) to 0.85 (90 degrees) on the thesis deltoid. The tension
  at I is then not F but T_I = F r / r_LoA: a user who needs the force on the bone at the
  insertion computes it from the two published arms.
- With constant thickness and no Poisson contraction the centerline is a thin string over
  the parallel curve at distance b, and r = r_LoA, T_I = F. They also coincide when the
  strand is free (straight, l = |I - O|, dl/dtheta = e_CB . dI/dtheta).
"""

from __future__ import annotations

from dataclasses import astuple, dataclass, fields
import functools
import math
from typing import NamedTuple

from .jit import jit

#: (b1i, b2i, b3i, b4i), i = 1..3 (De Groote et al. 2016)
FL_COEFFS = (
    (0.814483478343008, 1.05503342897057, 0.162384573599574, 0.0633034484654646),
    (0.433004984392647, 0.716775413397760, -0.0299471169706956, 0.200356847296188),
    (0.1, 1.0, 0.353553390593274, 0.0),
)
#: d1..d4 (De Groote et al. 2016, their published code)
FV_COEFFS = (-0.318323436899127, -8.149156043475250, -0.374121508647863, 0.885644059915004)
PASSIVE_KPE = 4.0
PASSIVE_E0 = 0.6


@jit
def active_force_length(l_norm):
    """f_L(l~): normalised active force at normalised fibre length (three Gaussians)."""
    out = 0.0
    for b1, b2, b3, b4 in FL_COEFFS:
        d = l_norm - b2
        w = b3 + b4 * l_norm
        out += b1 * math.exp(-0.5 * (d * d) / (w * w))
    return out


@jit
def force_velocity(v_norm):
    """f_V(v~), v~ = fibre velocity/(v_max l_opt), positive when lengthening; >= 0."""
    d1, d2, d3, d4 = FV_COEFFS
    x = d2 * v_norm + d3
    return max(0.0, d1 * math.log(x + math.sqrt(x * x + 1.0)) + d4)


@jit
def passive_force_length(l_norm):
    """f_PE(l~); zero below the optimal length."""
    if l_norm <= 1.0:
        return 0.0
    return (math.exp(PASSIVE_KPE * (l_norm - 1.0) / PASSIVE_E0) - 1.0) / (
        math.exp(PASSIVE_KPE) - 1.0
    )


@dataclass(frozen=True)
class HillParameters:
    max_isometric_force: float  # F_max [N]
    optimal_fiber_length: float  # l_opt [m]
    tendon_slack_length: float  # l_TS [m]
    pennation_angle: float  # phi_opt at l_opt [rad]
    max_contraction_velocity: float  # v_max [l_opt/s]
    activation_time_constant: float  # [s]
    deactivation_time_constant: float  # [s]

    def __post_init__(self):
        for name, v in self.__dict__.items():
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f'HillParameters.{name} must be finite and >= 0, got {v!r}')
        for name in (
            'max_isometric_force',
            'optimal_fiber_length',
            'max_contraction_velocity',
            'activation_time_constant',
            'deactivation_time_constant',
        ):
            if getattr(self, name) <= 0.0:
                raise ValueError(f'HillParameters.{name} must be > 0')
        if self.pennation_angle >= math.pi / 2:
            raise ValueError('HillParameters.pennation_angle must be < pi/2')

    @functools.cached_property
    def kernel_args(self) -> tuple:
        """Return the parameters as a plain tuple of floats in field order (``HillTuple``)."""
        return tuple(float(v) for v in astuple(self))


#: ``HillParameters`` as compiled code takes it: a plain tuple named by this record.
HillTuple = NamedTuple('HillTuple', [(f.name, float) for f in fields(HillParameters)])


class MuscleForce(NamedTuple):
    force: float  # along the tendon [N]
    active_force: float  # active part along the tendon [N]
    passive_force: float  # passive part along the tendon [N]
    fiber_length: float  # [m]
    normalized_fiber_length: float
    normalized_fiber_velocity: float
    cos_pennation: float


@jit
def hill_force(activation, length, length_rate, hill):
    """
    Return the fields of ``MuscleForce`` of a rigid-tendon Hill muscle (SI), as a tuple.

    ``hill``: ``HillParameters.kernel_args``. The fibre, at pennation phi with constant
    width l_M sin(phi) = l_opt sin(phi_opt), spans l_MT - l_TS along the tendon;
    F = F_max (a f_L f_V + f_PE) cos(phi); slack (l_MT <= l_TS) gives zero force.
    """
    p = HillTuple(*hill)
    along = length - p.tendon_slack_length
    if along <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0
    width = p.optimal_fiber_length * math.sin(p.pennation_angle)
    l_m = math.hypot(width, along)
    cos_phi = along / l_m
    v_m = length_rate * cos_phi  # rigid tendon: d l_M/dt = l_MT' cos(phi)
    l_norm = l_m / p.optimal_fiber_length
    v_norm = v_m / (p.max_contraction_velocity * p.optimal_fiber_length)
    a = min(1.0, max(0.0, activation))
    f_max = p.max_isometric_force
    active = f_max * a * active_force_length(l_norm) * force_velocity(v_norm) * cos_phi
    passive = f_max * passive_force_length(l_norm) * cos_phi
    return active + passive, active, passive, l_m, l_norm, v_norm, cos_phi


def muscle_force(
    activation: float, length: float, length_rate: float, p: HillParameters
) -> MuscleForce:
    """Force of a rigid-tendon Hill muscle at muscle-tendon length and rate (SI)."""
    return MuscleForce(*hill_force(float(activation), float(length), float(length_rate),
                                   p.kernel_args))


@jit
def activation_step(a, excitation, dt, tau_act, tau_deact):
    """
    Return the activation after dt [s] of an excitation held over the step (exact).

    da/dt = (u - a)/tau, tau = tau_act while u > a, else tau_deact; u is clamped to [0, 1].
    """
    u = min(1.0, max(0.0, excitation))
    if dt > 0.0:
        tau = tau_act if u > a else tau_deact
        return u + (a - u) * math.exp(-dt / tau)
    return a


class Activation:
    """First-order activation state a(t) driven by the excitation u in [0, 1]."""

    def __init__(self, p: HillParameters, a0: float = 0.0):
        self.p = p
        self.a = float(a0)

    def step(self, excitation: float, dt: float) -> float:
        p = self.p
        self.a = activation_step(self.a, float(excitation), float(dt),
                                 p.activation_time_constant, p.deactivation_time_constant)
        return self.a
