"""BatchPlant: N independent floating-crane plants stepped at once (arrays of shape (N,)).

Model: waves (`waves.py`) -> crane and target vessel motion (`vessel.py`, eq. 4-5) ->
crane tip A(t), deck point D(t) (exact, analytic) -> payload on an elastic rope
(`payload.py`, eq. 2, 7-9) <- winch drum <- hydraulic motor and servo valve
(`hydraulics.py`, eq. 11-14). State per plant:

    P (3), V (3)     payload position / velocity, world frame, z up
    L_u              unstretched rope paid out [m]
    u                rope speed at the drum, > 0 paying out [m/s]
    p_f              load pressure [Pa]
    x_s, v_s         servo-valve spool position [-1, 1] and its rate
    V_g              accumulator gas volume [m^3] (supply pressure p_s by the gas law)

Integrator (fixed step h, `max_step_s`; default 5 ms offline, 1 ms in the node):
  1. spool: exact zero-order-hold solution of the 80 Hz valve over h (`ValveZoh`),
     then the end stops; the flow uses the mean spool position over the step;
  2. payload + rope + drum + pressure: one linearly implicit midpoint step
     (Rosenbrock-Euler with gamma = 1/2):
         y+ = y + (I - h/2 J)^-1 h f(t + h/2, y)
     with the exact Jacobian J of the stiff couplings (rope axial stiffness and damping
     along e, rope geometric stiffness T/d across e, drum inertia, hydraulic
     compliance V_t/(4 beta_e), orifice flow-pressure coefficient K_c, leakage,
     friction slope). The linear system is solved in closed form per plant (no
     matrix solve): A-stable, 2nd order, exact for the quadratic energy of the linear
     parts (so the 22 Hz hydraulic mode, the rope mode and the valve are stable at
     h = 5 ms, and the midpoint rule conserves energy without losses);
  3. accumulator: explicit Euler (time constant of minutes).
Tip motion is evaluated analytically at t + h/2, so the forcing is 2nd-order too.

Simplifications (all documented in the module that models them): linear RAO vessel
motion (no reaction of the load on the vessel), long-crested sea, rope as one
Kelvin-Voigt element (no rope mass, no transverse rope vibration), ideal brake lock up
to its capacity, accumulator never emptied (supply pressure floored at the precharge).
"""
from __future__ import annotations

import copy
import math
from collections.abc import Mapping

import numpy as np

from hcs_plant_sim import hydraulics as hyd
from hcs_plant_sim import vessel as ves
from hcs_plant_sim import waves
from hcs_plant_sim.params import load_plant_params, merge_overrides

TRUTH_KEYS = ('wave_elevation_m', 'crane_tip_z_m', 'crane_tip_vz_mps', 'target_deck_z_m',
              'target_deck_vz_mps', 'payload_z_m', 'payload_vz_mps', 'relative_velocity_mps',
              'rope_length_m', 'rope_speed_mps', 'swing_alpha_rad', 'swing_beta_rad',
              'load_pressure_pa', 'rope_tension_n', 'spool_position', 'rope_slack', 'sim_time_s')

SENSOR_KEYS = ('heave_m', 'heave_rate_mps', 'heave_accel_mps2', 'roll_rad', 'pitch_rad',
               'yaw_rad', 'roll_rate_radps', 'pitch_rate_radps', 'yaw_rate_radps',
               'relative_velocity_mps', 'relative_distance_m', 'rope_length_m', 'rope_speed_mps',
               'drum_speed_radps', 'load_pressure_pa', 'supply_pressure_pa',
               'accumulator_pressure_pa', 'spool_position', 'brake_engaged',
               'tip_deck_range_m', 'tip_deck_rate_mps')   # boom-tip range sensor (DECK_RANGE)


def derived(params: dict) -> dict:
    """Rope-side drive constants and sizing figures (see hydraulics.py, config/plant.yaml)."""
    w, hy, va, rp = params['winch'], params['hydraulics'], params['valve'], params['rope']
    m = params['payload']['mass_kg']
    g = params['gravity_mps2']
    r, i = w['drum_radius_m'], w['gear_ratio']
    c_r = i * w['motor_displacement_m3prad'] / r
    m_w = (w['drum_inertia_kgm2'] + i * i * w['motor_inertia_kgm2']) / r ** 2
    b_r = i * i * w['viscous_damping_nms_per_rad'] / r ** 2
    c_h = hy['trapped_volume_m3'] / (4.0 * hy['bulk_modulus_pa'])
    k_v = va['rated_flow_m3ps'] / math.sqrt(va['rated_pressure_drop_pa'])
    p_static = m * g / c_r
    ps0 = hy['accumulator_initial_pa']
    q_hoist = k_v * math.sqrt(max(ps0 - p_static, 0.0))
    q_payout = k_v * math.sqrt(max(ps0 + p_static - hy['balance_valve_pressure_pa'], 0.0))
    k_hyd = c_r ** 2 / c_h
    return {
        'c_r_m3pm': c_r, 'winch_mass_kg': m_w, 'damping_nspm': b_r, 'capacitance_m3ppa': c_h,
        'valve_coeff': k_v, 'static_load_pressure_pa': p_static,
        'max_hoist_speed_mps': q_hoist / c_r, 'max_payout_speed_mps': q_payout / c_r,
        'pump_mean_speed_mps': hy['pump_flow_m3ps'] / c_r,
        'hydraulic_stiffness_npm': k_hyd,
        # drum-local hydraulic mode (rope much softer): sqrt(k_h / M_w)
        'hydraulic_natural_frequency_hz': math.sqrt(k_hyd / m_w) / (2 * math.pi),
        # eq. (13)-(14) classic omega_h with the payload rigidly attached (rope infinitely stiff)
        'hydraulic_natural_frequency_rigid_hz': math.sqrt(k_hyd / (m_w + m)) / (2 * math.pi),
        'motor_speed_at_2mps_rpm': 2.0 / r * i * 60.0 / (2 * math.pi),
        'rope_stiffness_at_20m_npm': rp['axial_stiffness_n'] / 20.0,
    }


def _apply_vessel_overrides(params, scenario):
    p = copy.deepcopy(params)
    vmap = {'crane': 'crane_vessel', 'target': 'target_vessel'}
    for v, dofs in (getattr(scenario, 'vessels', None) or {}).items():
        for dof, vals in dofs.items():
            p[vmap[v]][dof].update(vals)
    return p


def _build_sea(scenario, seeds):
    s = scenario.sea
    if s['type'] == 'harmonic':
        return waves.harmonic_sea(s['height_m'], s['omega_radps'], s['phase_rad'], s['random_B_m'],
                                  s['random_band_radps'], s['random_components'], seeds)
    return waves.spectrum_sea(s['hs_m'], s['tp_s'], s['gamma'], s['n_components'],
                              s['omega_min_radps'], s['omega_max_radps'], seeds)


class _SensorSnapshot(Mapping):
    """Lazily evaluated sensors() of one instant (state captured at creation)."""

    __slots__ = ('_pl', '_kin', '_t', '_P', '_V', '_L', '_u', '_p', '_ps', '_xs', '_brake', '_vals')

    def __init__(self, pl):
        self._pl, self._kin, self._t = pl, pl._kin, pl.t_s
        self._P, self._V, self._L, self._u, self._p = pl.P, pl.V, pl.L, pl.u, pl.p
        self._ps, self._xs, self._brake = pl.ps, pl.xs, pl.brake
        self._vals = {}

    def __iter__(self):
        return iter(SENSOR_KEYS)

    def __len__(self):
        return len(SENSOR_KEYS)

    def __contains__(self, key):
        return key in _SENSOR_SET

    def get(self, key, default=None):
        # Mapping.get would raise and catch a KeyError for a key the plant does not have
        return self[key] if key in _SENSOR_SET else default

    def _ch(self, d, name):
        col = self._kin[d, :, self._pl.points.index[name]]
        n = self._pl.n
        return col if col.shape[0] == n else col.repeat(n)     # a shared sea's one row, N times

    def __getitem__(self, key):
        v = self._vals.get(key)
        if v is not None:
            return v
        pl = self._pl
        cp = pl._cp
        if key == 'heave_m':
            v = self._ch(0, 'mru_z') - pl._mru_z0
        elif key == 'heave_rate_mps':
            v = cp(self._ch(1, 'mru_z'))
        elif key == 'heave_accel_mps2':
            (acc,) = pl.points.evaluate(self._t, (2,))
            col = acc[:, pl.points.index['mru_z']]
            v = col if col.shape[0] == pl.n else np.full(pl.n, col[0])
        elif key in _ANGLE_KEYS:
            d, name = _ANGLE_KEYS[key]
            v = cp(self._ch(d, name))
        elif key == 'relative_velocity_mps':
            col = self._kin[1, :, pl.points.index['deck_z']]
            # a shared sea's one deck row as a 0-d operand (same values as repeating it N times)
            v = self._V[2] - (col if col.shape[0] == pl.n else col.reshape(()))
        elif key == 'tip_deck_range_m':
            v = cp(self._ch(0, 'tip_z') - self._ch(0, 'deck_z'))
        elif key == 'tip_deck_rate_mps':
            v = cp(self._ch(1, 'tip_z') - self._ch(1, 'deck_z'))
        elif key == 'relative_distance_m':
            v = np.maximum(self._P[2] - self._ch(0, 'deck_z'), 0.0)
        elif key == 'rope_length_m':
            v = cp(self._L)
        elif key == 'rope_speed_mps':
            v = cp(self._u)
        elif key == 'drum_speed_radps':
            v = self._u / pl.r_d
        elif key == 'load_pressure_pa':
            v = cp(self._p)
        elif key in ('supply_pressure_pa', 'accumulator_pressure_pa'):
            v = cp(self._ps)
        elif key == 'spool_position':
            v = cp(self._xs)
        elif key == 'brake_engaged':
            v = cp(self._brake)
        else:
            raise KeyError(key)
        self._vals[key] = v
        return v


# the recorded state each truth field is computed from (truth_from_states)
TRUTH_NEEDS = {
    'wave_elevation_m': (), 'crane_tip_z_m': (), 'crane_tip_vz_mps': (), 'target_deck_z_m': (),
    'target_deck_vz_mps': (), 'payload_z_m': ('P',), 'payload_vz_mps': ('V',),
    'relative_velocity_mps': ('V',), 'rope_length_m': ('L',), 'rope_speed_mps': ('u',),
    'swing_alpha_rad': ('P',), 'swing_beta_rad': ('P',), 'load_pressure_pa': ('p',),
    'rope_tension_n': ('P', 'V', 'L', 'u'), 'spool_position': ('xs',),
    'rope_slack': ('P', 'V', 'L', 'u'), 'sim_time_s': (),
}
_ROPE_KEYS = frozenset(('swing_alpha_rad', 'swing_beta_rad', 'rope_tension_n', 'rope_slack'))

_ANGLE_KEYS = {'roll_rad': (0, 'roll'), 'pitch_rad': (0, 'pitch'), 'yaw_rad': (0, 'yaw'),
               'roll_rate_radps': (1, 'roll'), 'pitch_rate_radps': (1, 'pitch'),
               'yaw_rate_radps': (1, 'yaw')}
_SENSOR_SET = frozenset(SENSOR_KEYS)


_sum3 = np.add.reduce        # _sum3(X) of a (3, N) array: X[0] + X[1] + X[2], in that order
_sum = np.add.reduce
_ONE, _MINUS_ONE = np.asarray(1.0), np.asarray(-1.0)
_min = np.minimum.reduce     # ndarray.min / max without the method wrapper
_max = np.maximum.reduce


class _StepCoefficients:
    """The scalar coefficients of `BatchPlant._substep` for a step h, as 0-d arrays.

    Each is the very product the step used to form from the parameters (same operands,
    same order, so the same double); a 0-d array operand costs numpy less per
    operation than a Python float. Rebuilt whenever the parameters change (_setup,
    set_losses)."""

    def __init__(self, pl, h, zoh):
        a = 0.5 * h
        i_m = 1.0 / pl.m_w
        c_r, c_h = pl.c_r, pl.c_h
        c = np.asarray
        self.h, self.a, self.neg_h = c(h), c(a), c(-h)
        self.zero, self.half, self.one = c(0.0), c(0.5), c(1.0)
        self.ea, self.eta, self.g = c(pl.ea), c(pl.eta), c(pl.g)
        self.inv_m, self.a_m = c(1.0 / pl.m), c(a / pl.m)
        self.hg = c(h * pl.g)
        self.c_r, self.b_r, self.c_s = c(c_r), c(pl.b_r), c(pl.c_s)
        self.h_ch, self.a_ch = c(h / c_h), c(a / c_h)
        self.a_cr, self.a_cr_ch = c(a * c_r), c(a * c_r / c_h)
        self.hyd_a2 = a * a * c_r * c_r / c_h                      # a^2 c_r^2 / C_h (float)
        # brake released: drum inverse mass and its products
        self.i_m, self.h_im, self.a_im = c(i_m), c(h * i_m), c(a * i_m)
        self.k_im = c(self.hyd_a2 * i_m)
        self.neg_f_d = c(-pl.f_d)
        self.friction = (hyd.StribeckFriction(pl.f_s, pl.f_d, pl.v_s, pl.v_d)
                         if pl.f_s else None)
        self.p_bv, self.p_lam, self.k_v = c(pl.p_bv), c(pl.p_lam), c(pl.k_v)
        self.q_pump, self.p_cut, self.inv_band = c(pl.q_pump), c(pl.p_cut), c(1.0 / pl.p_band)
        self.v0, self.p0 = c(pl.v0), c(pl.p0)
        ph, gm = zoh.phi, zoh.gam
        self.phi00, self.phi01, self.phi10, self.phi11 = (c(ph[0, 0]), c(ph[0, 1]),
                                                          c(ph[1, 0]), c(ph[1, 1]))
        self.gam0, self.gam1 = c(gm[0]), c(gm[1])


class BatchPlant:
    """N independent plants; see the module docstring for model and integrator.

    params: plant parameter dict (`params.load_plant_params()`; None = config/plant.yaml);
        the scenario's `plant_overrides`, `payload_mass_kg` and `vessels` are applied on top.
    seed: int (every plant sees the same sea, realisation scenario.seed + seed) or a
        sequence of N ints (one realisation per plant).
    max_step_s: internal fixed step (step() divides each call into equal sub-steps <= it).
    """

    def __init__(self, params, scenario, n: int = 1, seed=0, max_step_s: float = 0.005):
        base = params if params is not None else load_plant_params()
        if getattr(scenario, 'plant_overrides', None):
            base = merge_overrides(base, scenario.plant_overrides, scenario.source)
        base = copy.deepcopy(base)
        base['payload']['mass_kg'] = float(scenario.payload_mass_kg)
        self.params = _apply_vessel_overrides(base, scenario)
        self.scenario = scenario
        self.n = int(n)
        if np.ndim(seed) == 0:
            self.seeds = [int(scenario.seed) + int(seed)] * self.n
        else:
            self.seeds = [int(scenario.seed) + int(s) for s in seed]
            if len(self.seeds) != self.n:
                raise ValueError(f'seed: expected {self.n} seeds, got {len(self.seeds)}')
        self.max_step_s = float(max_step_s)
        self.scalar_path = True           # N = 1: plain-float step (same maths)
        self.losses = True
        self._zoh = {}
        self._setup()
        self.reset()

    # ------------------------------------------------------------------ setup
    def _setup(self):
        self._coef = {}
        P = self.params
        d = derived(P)
        self.derived = d
        self.g = P['gravity_mps2']
        self.m = P['payload']['mass_kg']
        self.ea = P['rope']['axial_stiffness_n']
        self.eta = P['rope']['damping_time_s']
        self.c_r = d['c_r_m3pm']
        self.m_w = d['winch_mass_kg']
        self.b_r = d['damping_nspm']
        self.c_h = d['capacitance_m3ppa']
        self.k_v = d['valve_coeff']
        w, hy, va = P['winch'], P['hydraulics'], P['valve']
        self.f_s, self.f_d = w['friction_static_n'], w['friction_dynamic_n']
        self.v_s, self.v_d = w['stribeck_static_velocity_mps'], w['stribeck_dynamic_velocity_mps']
        self.brake_cap = w['brake_holding_force_n']
        self.r_d = w['drum_radius_m']
        self.c_s = hy['leakage_m3ps_per_pa']
        self.p_bv = hy['balance_valve_pressure_pa']
        self.p_lam = va['laminar_pressure_pa']
        self.q_pump, self.p_cut, self.p_band = hy['pump_flow_m3ps'], hy['pump_cutoff_pressure_pa'], hy['pump_cutoff_band_pa']
        self.v0, self.p0, self.n_poly = hy['accumulator_volume_m3'], hy['accumulator_precharge_pa'], hy['polytropic_index']
        self.valve_fn, self.valve_zeta = va['natural_frequency_hz'], va['damping_ratio']
        self.slack_n = P['rope']['slack_threshold_n']
        self.l_min, self.l_max = P['rope']['min_length_m'], P['rope']['max_length_m']
        # kinematics of the vessels' points
        sea = _build_sea(self.scenario, self.seeds)
        self.sea = sea
        cv, tv = P['crane_vessel'], P['target_vessel']
        rc = ves.dof_response(sea, cv)
        rt = ves.dof_response(sea, tv, tv['wave_phase_lag_rad'])
        tip = cv['crane_tip_m']
        L0 = float(self.scenario.initial_rope_length_m)
        clear = self.scenario.deck_clearance_m
        clear = tv['deck_clearance_m'] if clear is None else float(clear)
        deck = tv['deck_point_m']
        origin_t = (tip[0] - deck[0], tip[1] - deck[1], tip[2] - L0 - clear - deck[2])
        ps = ves.PointSet(sea)
        ps.add_point('tip_', rc, tip)
        ps.add_point('deck_', rt, deck, origin_t)
        ps.add_point('mru_', rc, cv['mru_m'])
        ps.add('roll', rc[3])
        ps.add('pitch', rc[4])
        ps.add('yaw', rc[5])
        ps.add('wave', sea.amplitude_m.astype(complex))
        self.points = ps.finalize()
        self._mru_z0 = cv['mru_m'][2]
        ix = ps.index
        self._i_tip = (ix['tip_x'], ix['tip_y'], ix['tip_z'])
        self._tip_rows = list(self._i_tip)
        assert self._i_tip == (0, 1, 2)
        self._shared = self.points._shared

    def _valve(self, h):
        z = self._zoh.get(h)
        if z is None:
            z = self._zoh[h] = hyd.ValveZoh(self.valve_fn, self.valve_zeta, h)
        return z

    def _coefficients(self, h):
        c = self._coef.get(h)
        if c is None:
            c = self._coef[h] = _StepCoefficients(self, h, self._valve(h))
        return c

    def set_losses(self, enabled: bool):
        """Switch rope damping, viscous damping, friction and leakage on/off (tests)."""
        self.losses = bool(enabled)
        self._coef = {}
        if not enabled:
            self.eta = 0.0
            self.b_r = 0.0
            self.f_s = self.f_d = 0.0
            self.c_s = 0.0
        else:
            self._setup()

    # ------------------------------------------------------------------ state
    def reset(self):
        n = self.n
        self.t_s = 0.0
        self._kin = self.points.evaluate_pv(0.0)
        self._ktab = None
        pos, vel = self._kin
        it = self._i_tip
        ax, ay, az = (np.broadcast_to(pos[:, i], (n,)).copy() for i in it)
        vax, vay, vaz = (np.broadcast_to(vel[:, i], (n,)).copy() for i in it)
        L0 = float(self.scenario.initial_rope_length_m)
        s0 = self.m * self.g * L0 / self.ea
        self.P = np.stack([ax, ay, az - (L0 + s0)])
        self.V = np.stack([vax, vay, vaz])
        self.L = np.full(n, L0)
        self.u = np.zeros(n)
        self.p = np.full(n, self.m * self.g / self.c_r)
        self.xs = np.zeros(n)
        self.vs = np.zeros(n)
        p_init = self.params['hydraulics']['accumulator_initial_pa']
        self.vg = np.full(n, hyd.accumulator_gas_volume(p_init, self.v0, self.p0, self.n_poly))
        self.ps = np.full(n, p_init)
        self.brake = np.ones(n, dtype=bool)
        self._brake_any = True
        self._owned = False
        self.brake_slipping = np.zeros(n, dtype=bool)
        self.tension = np.full(n, self.m * self.g)
        self._cache_t = None

    def set_brake(self, engaged):
        """Engage (True) or release (False) the drum brake, scalar or (N,) bool."""
        self.brake = np.broadcast_to(np.asarray(engaged, dtype=bool), (self.n,)).copy()
        self._brake_any = bool(self.brake.any())

    def finite(self) -> np.ndarray:
        """(N,) True where the whole state is finite."""
        ok = np.isfinite(self.P).all(axis=0) & np.isfinite(self.V).all(axis=0)
        ok &= np.isfinite(self.L) & np.isfinite(self.u) & np.isfinite(self.p) & np.isfinite(self.ps)
        return ok

    def get_state(self) -> dict:
        return {k: np.copy(getattr(self, k)) for k in
                ('P', 'V', 'L', 'u', 'p', 'xs', 'vs', 'vg', 'ps',
                 'brake', 'tension')} | {'t_s': self.t_s}

    def set_state(self, state: dict):
        for k, v in state.items():
            if k == 't_s':
                self.t_s = float(v)
            else:
                setattr(self, k, np.array(v, dtype=bool if k == 'brake' else float))
        self._owned = False
        self._brake_any = bool(self.brake.any())
        self._kin = self.points.evaluate_pv(self.t_s)
        self._ktab = None
        self._cache_t = None

    # ------------------------------------------------------------------ step
    def step(self, spool_command, duration_s: float):
        """Advance every plant by duration_s with the spool command held (ZOH).

        spool_command: scalar or (N,), clipped to [-1, 1] (non-finite -> 0)."""
        cmd = np.asarray(spool_command, dtype=float)
        if cmd.shape != (self.n,):
            cmd = np.broadcast_to(cmd, (self.n,))
        if not math.isfinite(float(_sum(cmd))):                  # a finite sum: all finite
            cmd = np.where(np.isfinite(cmd), cmd, 0.0)        # non-finite -> 0
        cmd = np.minimum(np.maximum(cmd, _MINUS_ONE), _ONE)
        k = max(1, int(math.ceil(duration_s / self.max_step_s - 1e-9)))
        h = duration_s / k
        zoh = self._valve(h)
        if self.n == 1 and self.scalar_path:
            c = float(cmd[0])
            if not self._owned:
                for name in ('P', 'V', 'L', 'u', 'p', 'xs', 'vs', 'vg', 'ps'):
                    setattr(self, name, np.array(getattr(self, name), dtype=float))
                self._owned = True
            for _ in range(k):
                self._substep_scalar(c, h, zoh)
        else:
            self._owned = False
            for _ in range(k):
                self._substep(cmd, h, zoh)
        self._cache_t = None

    def _substep_scalar(self, cmd, h, zoh):
        """The same step as `_substep` for N = 1 in plain floats (math): ~10x faster.

        test_batch_truth checks it against the array path to rounding."""
        a = 0.5 * h
        m, g = self.m, self.g
        sqrt = math.sqrt
        kin1 = self._next_kin(h)
        k0, k1 = self._kin, kin1
        ax = 0.5 * (float(k0[0, 0, 0]) + float(k1[0, 0, 0]))
        ay = 0.5 * (float(k0[0, 0, 1]) + float(k1[0, 0, 1]))
        az = 0.5 * (float(k0[0, 0, 2]) + float(k1[0, 0, 2]))
        vax = 0.5 * (float(k0[1, 0, 0]) + float(k1[1, 0, 0]))
        vay = 0.5 * (float(k0[1, 0, 1]) + float(k1[1, 0, 1]))
        vaz = 0.5 * (float(k0[1, 0, 2]) + float(k1[1, 0, 2]))
        P, V = self.P, self.V
        px, py, pz = float(P[0, 0]), float(P[1, 0]), float(P[2, 0])
        vx, vy, vz = float(V[0, 0]), float(V[1, 0]), float(V[2, 0])
        dx, dy, dz = px - ax, py - ay, pz - az
        d = sqrt(dx * dx + dy * dy + dz * dz)
        ex, ey, ez = dx / d, dy / d, dz / d
        L, u, p = float(self.L[0]), float(self.u[0]), float(self.p[0])
        ps = float(self.ps[0])
        ve = ex * vx + ey * vy + ez * vz
        vae = ex * vax + ey * vay + ez * vaz
        k = self.ea / L
        c = self.eta * k
        t_raw = k * (d - L) + c * (ve - vae - u)
        if t_raw > 0.0:
            T = t_raw
        else:
            T = k = c = 0.0
        f_s, f_d = self.f_s, self.f_d
        c_r, c_h = self.c_r, self.c_h
        i_m = 1.0 / self.m_w
        slip = False
        if self.brake[0]:
            if abs(T - c_r * p) <= self.brake_cap:
                u = 0.0
                i_m = 0.0
            else:
                slip = True
                f_s += self.brake_cap
                f_d += self.brake_cap
        self.brake_slipping = np.array([slip])
        if not f_s:
            ff = dff = 0.0
        else:
            au = abs(u)
            v_s, v_d = self.v_s, self.v_d
            r1 = min(au / v_s, 1.0)
            r2 = min(max((au - v_s) / (v_d - v_s), 0.0), 1.0)
            mag = f_s * r1 * r1 * (3.0 - 2.0 * r1) + (f_d - f_s) * r2 * r2 * (3.0 - 2.0 * r2)
            dmag = (6.0 / v_s) * f_s * r1 * (1.0 - r1) + (6.0 / (v_d - v_s)) * (f_d - f_s) * r2 * (1.0 - r2)
            ff = -math.copysign(mag, u) if u != 0.0 else 0.0
            dff = -dmag
        xs, vs = float(self.xs[0]), float(self.vs[0])
        xn, vn = zoh.step(xs, vs, cmd)
        xm = 0.5 * (xs + xn)
        # orifice law (hydraulics.orifice_flow)
        dpv = ps - p if xm >= 0.0 else ps + p - self.p_bv
        if dpv < 0.0:
            dpv = 0.0
        p_lam = self.p_lam
        sq = sqrt(dpv if dpv > p_lam else p_lam)
        kx = self.k_v * xm
        q = kx * dpv / sq
        kc = abs(kx) * (1.0 if dpv < p_lam else 0.5) / sq
        r_u = (h * i_m) * (T - c_r * p - self.b_r * u + ff)
        r_p = (h / c_h) * (q + c_r * u - self.c_s * p)
        r_l = h * u
        tm = T / m
        r_pe = h * ve
        r_ve = -h * (tm + g * ez)
        d_p = 1.0 + (a / c_h) * (kc + self.c_s)
        e_u = 1.0 + a * (self.b_r - dff) * i_m + (a * a * c_r * c_r / c_h) * i_m / d_p
        r_uu = r_u - (a * c_r) * r_p * i_m / d_p
        mu = a * (1.0 / m + i_m / e_u)
        gk = a * k + c
        r_sig = r_pe - r_l
        nu = (r_ve - r_uu / e_u - k * r_sig * mu) / (1.0 + gk * mu)
        f_inc = k * r_sig + gk * nu
        dve = r_ve - (a / m) * f_inc
        du = (r_uu + a * i_m * f_inc) / e_u
        dp = (r_p + (a * c_r / c_h) * du) / d_p
        dpe = r_pe + a * dve
        q_t = a * tm / d
        den = 1.0 / (1.0 + a * q_t)
        hge = h * g * ez
        rvx, rvy, rvz = hge * ex, hge * ey, hge * ez - h * g
        rpx, rpy, rpz = h * vx - r_pe * ex, h * vy - r_pe * ey, h * vz - r_pe * ez
        dvx = (rvx - q_t * rpx) * den
        dvy = (rvy - q_t * rpy) * den
        dvz = (rvz - q_t * rpz) * den
        P[0, 0] = px + rpx + a * dvx + dpe * ex
        P[1, 0] = py + rpy + a * dvy + dpe * ey
        P[2, 0] = pz + rpz + a * dvz + dpe * ez
        V[0, 0] = vx + dvx + dve * ex
        V[1, 0] = vy + dvy + dve * ey
        V[2, 0] = vz + dvz + dve * ez
        L = L + (r_l + a * du)
        u = u + du
        if L < self.l_min:
            L, u = self.l_min, max(u, 0.0)          # two-block end stop
        elif L > self.l_max:
            L, u = self.l_max, min(u, 0.0)          # drum capacity end stop
        self.L[0] = L
        self.u[0] = u
        self.p[0] = p + dp
        self.xs[0], self.vs[0] = xn, vn
        qp = self.q_pump * min(max((self.p_cut - ps) / self.p_band, 0.0), 1.0)
        vg = min(float(self.vg[0]) + h * (abs(q) - qp), self.v0)
        self.vg[0] = vg
        self.ps[0] = self.p0 * (self.v0 / vg) ** self.n_poly
        self.t_s += h
        self._kin = kin1

    def precompute_kinematics(self, duration_s: float, h: float, max_bytes: float = 5e7) -> bool:
        """Tabulate the vessel kinematics at t = k h (k = 1 .. duration/h) from the current
        time on, so that fixed-step runs (run_closed_loop) look them up instead of
        evaluating the wave sums every step. Values are identical; skipped (False) when
        the table would exceed max_bytes (per-plant seas with many components)."""
        steps = int(math.ceil(duration_s / h - 1e-9))
        shape = self._kin.shape
        if steps * shape[0] * shape[1] * shape[2] * 8 > max_bytes:
            self._ktab = None
            return False
        t = self.t_s + h * np.arange(1, steps + 1)
        tab = self.points.evaluate_pv_many(t)
        self._ktab = tab
        # the tip (channels 0..2) at mid-step, (start + end) * 0.5 as _next_kin_mid computes
        # it, laid out (T, pos|vel, xyz, N); a shared sea's single row is repeated for the
        # N plants when that fits in max_bytes (numpy is faster on equal shapes than
        # broadcasting a (3, 1) operand)
        prev = np.concatenate([self._kin[None], tab[:-1]])
        mid = ((prev[:, :, :, 0:3] + tab[:, :, :, 0:3]) * 0.5).transpose(0, 1, 3, 2)
        if mid.shape[3] == 1 and steps * 6 * self.n * 8 <= max_bytes:
            mid = np.broadcast_to(mid, mid.shape[:3] + (self.n,))
        self._mtab = np.ascontiguousarray(mid)
        self._ktab_t = t.tolist()
        self._ktab_h = h
        self._ktab_i = 0
        return True

    def _next_kin(self, h):
        tab = self._ktab
        if tab is not None:
            i = self._ktab_i
            if h == self._ktab_h and i < len(tab) and abs(self._ktab_t[i] - (self.t_s + h)) < 1e-9:
                self._ktab_i = i + 1
                return tab[i]
            self._ktab = None
        return self.points.evaluate_pv(self.t_s + h)

    def _next_kin_mid(self, h):
        """(kinematics at t + h, tip position (3, N|1) and velocity (3, N|1) at t + h/2)."""
        tab = self._ktab
        if tab is not None:
            i = self._ktab_i
            if h == self._ktab_h and i < len(tab) and abs(self._ktab_t[i] - (self.t_s + h)) < 1e-9:
                self._ktab_i = i + 1
                mid = self._mtab[i]
                return tab[i], mid[0], mid[1]
            self._ktab = None
        kin1 = self.points.evaluate_pv(self.t_s + h)
        # tip at t + h/2 (average of the exact end values: 2nd order like the step);
        # the tip is channels 0..2 of the point set
        mid = (self._kin[:, :, 0:3] + kin1[:, :, 0:3]) * 0.5
        return kin1, mid[0].T, mid[1].T

    def _substep(self, cmd, h, zoh):
        """One implicit step of every plant, arrays (N,) (see the module docstring).

        The scalar coefficients come from `_StepCoefficients` (0-d arrays: the same values,
        numpy combines them with arrays faster than Python floats); `_substep_scalar` is
        the same step in plain floats (test_batch_truth holds the two together)."""
        cf = self._coefficients(h)
        kin1, a_mid, va_mid = self._next_kin_mid(h)
        P, V = self.P, self.V
        D = P - a_mid                                     # (3, N) tip -> payload
        d = np.sqrt(_sum3(D * D))                         # |D|
        e = D * (cf.one / d)
        ez = e[2]
        L, u, p = self.L, self.u, self.p
        ve = _sum3(e * V)                                 # e.V
        vae = _sum3(e * va_mid)                           # e.V_tip
        k = cf.ea / L
        c = cf.eta * k
        t_raw = k * (d - L) + c * (ve - vae - u)
        if _min(t_raw) > 0.0:                             # all taut (NaN: not)
            T = t_raw
        else:
            taut = t_raw > 0.0
            T = np.where(taut, t_raw, 0.0)
            k = np.where(taut, k, 0.0)
            c = np.where(taut, c, 0.0)
        # brake: ideal lock up to its capacity, else slipping with its (dynamic) friction
        c_r = cf.c_r
        friction = cf.friction
        if self._brake_any:
            f_s, f_d = self.f_s, self.f_d
            brake = self.brake
            held = np.abs(T - c_r * p) <= self.brake_cap
            locked = brake & held
            slip = brake & ~held
            self.brake_slipping = slip
            u = np.where(locked, 0.0, u)
            i_m = np.where(locked, 0.0, 1.0 / self.m_w)
            h_im, a_im, k_im = cf.h * i_m, cf.a * i_m, cf.hyd_a2 * i_m
            if slip.any():
                f_s = f_s + np.where(slip, self.brake_cap, 0.0)
                f_d = f_d + np.where(slip, self.brake_cap, 0.0)
                friction = None
        else:
            f_s, f_d = self.f_s, self.f_d
            i_m, h_im, a_im, k_im = cf.i_m, cf.h_im, cf.a_im, cf.k_im
        # friction eq. (11)-(12) and its slope
        if not (self.f_s or np.any(f_s)):
            ff, dff = 0.0, 0.0
        else:
            abs_u = np.abs(u)
            if _min(abs_u) > self.v_d:                    # eq. (12), sliding
                ff, dff = (cf.neg_f_d if friction is not None else -f_d) * np.sign(u), 0.0
            elif friction is not None:
                ff, dff = friction(u, abs_u)
            else:
                ff, dff = hyd.stribeck_mu(u, f_s, f_d, self.v_s, self.v_d)
        # servo valve (exact ZOH, hydraulics.ValveZoh) and orifice flow at the mean spool
        xs, vs = self.xs, self.vs
        xn = cf.phi00 * xs + cf.phi01 * vs + cf.gam0 * cmd
        vn = cf.phi10 * xs + cf.phi11 * vs + cf.gam1 * cmd
        if _max(np.abs(xn)) > 1.0:
            hit = np.abs(xn) > 1.0
            xn = np.minimum(np.maximum(xn, -1.0), 1.0)
            vn = np.where(hit, 0.0, vn)
        xm = (xs + xn) * cf.half
        # orifice law (hydraulics.orifice_flow, inlined)
        ps = self.ps
        dpv = np.maximum(np.where(xm >= cf.zero, ps - p, ps + p - cf.p_bv), cf.zero)
        p_lam = cf.p_lam
        sq = np.sqrt(np.maximum(dpv, p_lam))
        kx = cf.k_v * xm
        q = kx * dpv / sq
        kc = np.abs(kx) * np.where(dpv < p_lam, cf.one, cf.half) / sq
        # explicit increments h f(t + h/2, y)
        r_u = h_im * (T - c_r * p - cf.b_r * u + ff)
        r_p = cf.h_ch * (q + c_r * u - cf.c_s * p)
        r_l = cf.h * u
        tm = T * cf.inv_m
        r_pe = cf.h * ve
        r_ve = cf.neg_h * (tm + cf.g * ez)
        # --- axial subsystem (closed-form solution of (I - a J) D = r)
        a, one = cf.a, cf.one
        d_p = one + cf.a_ch * (kc + cf.c_s)
        e_u = one + a * (cf.b_r - dff) * i_m + k_im / d_p
        r_uu = r_u - cf.a_cr * r_p * i_m / d_p
        mu = a * (cf.inv_m + i_m / e_u)
        gk = a * k + c
        r_sig = r_pe - r_l
        k_sig = k * r_sig
        nu = (r_ve - r_uu / e_u - k_sig * mu) / (one + gk * mu)
        f_inc = k_sig + gk * nu
        dve = r_ve - cf.a_m * f_inc
        du = (r_uu + a_im * f_inc) / e_u
        dp = (r_p + cf.a_cr_ch * du) / d_p
        dpe = r_pe + a * dve
        # --- transverse subsystem (geometric stiffness T/d)
        q_t = a * tm / d
        # r_V_perp = h*(0,0,-g) - (e.h*(0,0,-g)) e ;  r_P_perp = h V - r_pe e
        rv = (cf.hg * ez) * e
        rv[2] -= cf.hg
        rp = cf.h * V - r_pe * e
        dv = (rv - q_t * rp) / (one + a * q_t)
        self.P = P + rp + a * dv + dpe * e
        self.V = V + dv + dve * e
        L = L + (r_l + a * du)
        u = u + du
        if _min(L) < self.l_min or _max(L) > self.l_max:
            # two-block / drum-capacity end stops: the drum stops there (rope cannot
            # go shorter / longer), only motion away from the stop is allowed
            lo, hi = L < self.l_min, L > self.l_max
            u = np.where(lo, np.maximum(u, 0.0), np.where(hi, np.minimum(u, 0.0), u))
            L = np.minimum(np.maximum(L, self.l_min), self.l_max)
        self.L = L
        self.u = u
        self.p = p + dp
        self.xs, self.vs = xn, vn
        # supply: accumulator gas volume (explicit), pump compensator
        qp = cf.q_pump * np.minimum(np.maximum((cf.p_cut - ps) * cf.inv_band, cf.zero), one)
        vg = np.minimum(self.vg + cf.h * (np.abs(q) - qp), cf.v0)
        self.vg = vg
        self.ps = cf.p0 * (cf.v0 / vg) ** self.n_poly
        self.t_s += h
        self._kin = kin1

    # ------------------------------------------------------------------ outputs
    def _cp(self, x):
        # the array path never mutates a state array after the step that made it, so
        # views are safe snapshots; the N = 1 float path writes in place: copy there
        return x.copy() if self.n == 1 else x

    def _outputs(self):
        if self._cache_t == self.t_s:
            return self._cache
        n = self.n
        kin = self._kin
        # tension and swing angles from the state and the tip (channels 0..2)
        tip = kin[0, :, 0:3].T
        vtip = kin[1, :, 0:3].T
        P, V = self.P, self.V
        dx, dy, dz = P[0] - tip[0], P[1] - tip[1], P[2] - tip[2]
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        sdot = (dx * (V[0] - vtip[0]) + dy * (V[1] - vtip[1]) + dz * (V[2] - vtip[2])) / d - self.u
        k = self.ea / self.L
        tension = np.maximum(k * (d - self.L) + self.eta * k * sdot, 0.0)
        if kin.shape[1] != n:
            full = np.empty((2, n, kin.shape[2]))
            full[:] = kin
            kin = full
        out = {
            'pos': kin[0], 'vel': kin[1], 'ix': self.points.index, 'd': d,
            'tension': tension,
            'alpha': np.arccos(np.minimum(np.maximum(dx / d, -1.0), 1.0)),
            'beta': np.arctan2(-dz, dy),
        }
        self._cache, self._cache_t = out, self.t_s
        return out

    def truth(self) -> dict:
        """Ground truth, the PlantTruth fields, arrays (N,) (sim_time_s: (N,) too)."""
        o = self._outputs()
        pos, vel, ix = o['pos'], o['vel'], o['ix']
        deck_vz = vel[:, ix['deck_z']]
        cp = self._cp
        return {
            'wave_elevation_m': cp(pos[:, ix['wave']]),
            'crane_tip_z_m': cp(pos[:, ix['tip_z']]),
            'crane_tip_vz_mps': cp(vel[:, ix['tip_z']]),
            'target_deck_z_m': cp(pos[:, ix['deck_z']]),
            'target_deck_vz_mps': cp(deck_vz),
            'payload_z_m': cp(self.P[2]),
            'payload_vz_mps': cp(self.V[2]),
            'relative_velocity_mps': self.V[2] - deck_vz,
            'rope_length_m': cp(self.L),
            'rope_speed_mps': cp(self.u),
            'swing_alpha_rad': o['alpha'],
            'swing_beta_rad': o['beta'],
            'load_pressure_pa': cp(self.p),
            'rope_tension_n': o['tension'],
            'spool_position': cp(self.xs),
            'rope_slack': o['tension'] <= self.slack_n,
            'sim_time_s': np.full(self.n, self.t_s),
        }

    def sensors(self):
        """What the emulated devices measure (noise-free; devices.py adds errors).

        Keys SENSOR_KEYS, arrays (N,). For N > 1 a read-only mapping that computes each
        entry on first access from a snapshot of the state (cheap when a law reads only
        a few keys); for N = 1 a plain dict."""
        snap = _SensorSnapshot(self)
        if self.n == 1:
            return {k: snap[k] for k in SENSOR_KEYS}
        return snap

    def truth_from_states(self, t_s, P, V, L, u, p, xs, keys=TRUTH_KEYS) -> dict:
        """The truth() fields `keys` for recorded states, vectorised over time.

        t_s (T,); P, V (T, 3, N); L, u, p, xs (T, N); a state no key needs may be None
        (TRUTH_NEEDS). Returns arrays (N, T) equal to what truth() returns at those states
        (run_closed_loop records only the state and calls this once at the end)."""
        keys = tuple(keys)
        unknown = [k for k in keys if k not in TRUTH_NEEDS]
        if unknown:
            raise KeyError(unknown[0])
        kin = self.points.evaluate_pv_many(t_s)                    # (T, 2, N|1, C)
        ix = self.points.index
        pos, vel = kin[:, 0], kin[:, 1]                             # (T, N|1, C)
        n = next(a.shape[-1] for a in (P, V, L, u, p, xs) if a is not None)

        def ch(arr, name):
            return np.broadcast_to(arr[:, :, ix[name]], (arr.shape[0], n))
        rope = {}
        if any(k in _ROPE_KEYS for k in keys):
            tip = np.moveaxis(pos[:, :, 0:3], 2, 1)                 # (T, 3, N|1)
            D = P - tip
            dx, dy, dz = D[:, 0], D[:, 1], D[:, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz)
            rope.update(dx=dx, dy=dy, dz=dz, d=d)
            if 'rope_tension_n' in keys or 'rope_slack' in keys:
                vtip = np.moveaxis(vel[:, :, 0:3], 2, 1)
                W = V - vtip
                sdot = (dx * W[:, 0] + dy * W[:, 1] + dz * W[:, 2]) / d - u
                k = self.ea / L
                rope['tension'] = np.maximum(k * (d - L) + self.eta * k * sdot, 0.0)
        fields = {
            'wave_elevation_m': lambda: ch(pos, 'wave'),
            'crane_tip_z_m': lambda: ch(pos, 'tip_z'),
            'crane_tip_vz_mps': lambda: ch(vel, 'tip_z'),
            'target_deck_z_m': lambda: ch(pos, 'deck_z'),
            'target_deck_vz_mps': lambda: ch(vel, 'deck_z'),
            'payload_z_m': lambda: P[:, 2],
            'payload_vz_mps': lambda: V[:, 2],
            'relative_velocity_mps': lambda: V[:, 2] - ch(vel, 'deck_z'),
            'rope_length_m': lambda: L,
            'rope_speed_mps': lambda: u,
            'swing_alpha_rad': lambda: np.arccos(np.minimum(np.maximum(rope['dx'] / rope['d'], -1.0), 1.0)),
            'swing_beta_rad': lambda: np.arctan2(-rope['dz'], rope['dy']),
            'load_pressure_pa': lambda: p,
            'rope_tension_n': lambda: rope['tension'],
            'spool_position': lambda: xs,
            'rope_slack': lambda: rope['tension'] <= self.slack_n,
            'sim_time_s': lambda: np.broadcast_to(np.asarray(t_s, dtype=float)[:, None], (len(t_s), n)),
        }
        return {key: np.ascontiguousarray(np.asarray(fields[key]()).T) for key in keys}

    def mechanical_energy(self) -> np.ndarray:
        """Payload KE + PE + rope strain + drum KE + compressed-oil energy (J), (N,).

        A conserved quantity only with a fixed crane tip, the valve closed and the losses
        off (test_energy); rope strain energy 1/2 (EA/L_u) s^2."""
        o = self._outputs()
        s = np.maximum(o['d'] - self.L, 0.0)
        k = self.ea / self.L
        ke = 0.5 * self.m * np.einsum('ij,ij->j', self.V, self.V)
        pe = self.m * self.g * self.P[2]
        return ke + pe + 0.5 * k * s * s + 0.5 * self.m_w * self.u ** 2 + 0.5 * self.c_h * self.p ** 2
