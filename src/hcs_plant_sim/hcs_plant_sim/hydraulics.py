"""Electro-hydraulic winch drive: servo valve, eq. (13)-(14), supply, balance valve, friction.

The derivation; the laws themselves are written once, in `kernels.py` (`valve_zoh`,
`orifice`, `friction`, `pump_flow`, `accumulator_pressure`, `plant_step`).

All quantities of the drive are expressed at the rope (drum circumference), which keeps
the coupled integrator in `plant.py` scalar per plant:

    c_r = i_g D_m / r_d        rope-side displacement [m^3 per m of rope]
    M_w = (J_drum + i_g^2 J_1) / r_d^2              equivalent winch mass [kg]
    B_r = i_g^2 B_t / r_d^2                          viscous damping at the rope [N s/m]
    u   = r_d omega_drum        rope speed, > 0 paying out;  theta_m' = -i_g u / r_d
                                (motor turning in the hoisting direction is positive)

Servo valve (Table 1: 80 Hz, 0.8), spool position x in [-1, 1] (+1 = full hoist):

    x'' = omega_v^2 (x_cmd - x) - 2 zeta_v omega_v x',   |x| <= 1 (end stops)

integrated exactly over a step with the command held (zero-order hold,
`kernels.valve_zoh` with `plant.valve_zoh_matrices`), then clipped to the stops (the
velocity is zeroed at a stop).

Orifice law of a critically-centred 4-way valve with load pressure p_f = p_A - p_B,
supply p_s, tank 0 (K_v = Q_rated / sqrt(dp_rated)):

    x >= 0:  Q_f = K_v x sqrt(p_s - p_f)                           (hoist)
    x <  0:  Q_f = K_v x sqrt(p_s + p_f - p_bv)                     (pay out)

The balance (counterbalance) valve, Table 1 20 bar, sits in the load-holding line: paying
out, the oil leaving the loaded chamber has to open it, so p_bv is lost across it; a
load-holding check keeps the flow from reversing into the supply (the square root's
argument is clipped at 0, so with the spool open towards hoisting and p_f > p_s the load
cannot run back). Below `laminar_pressure_pa` the root is replaced by a linear law with
the same value at the joint (laminar leakage region) so that dQ/dp is bounded.

Flow continuity, eq. (13), with theta_m' = -i_g u / r_d:

    Q_f = D_m theta_m' + V_t/(4 beta_e) p_f' + C_s1 p_f
    =>  C_h p_f' = Q_f + c_r u - C_s1 p_f,   C_h = V_t / (4 beta_e)

Torque balance, eq. (14), at the motor shaft, D_m p_f = J_1 theta_m'' + B_t theta_m' + T_w,
with the drum (inertia, rope tension T, friction) behind the gear, at the rope:

    M_w u' = T - c_r p_f - B_r u - F_f(u)

Friction F_f, eq. (11)-(12): Coulomb friction with the Stribeck-type velocity law of
ADAMS (cubic step from 0 to mu_s f_n at v_s, then to mu_d f_n at v_d); mu f_n is lumped
into `friction_static_n` / `friction_dynamic_n` at the rope (drum bearings, gear, sheave).
The rope is fixed on the drum (dead wraps), so rope-drum slip of eq. (11) is not
modelled; the brake is an ideal lock up to `brake_holding_force_n` (the rope-side pull
it can hold); beyond it the drum slips with the dynamic friction of the brake
(reported). The contact law eq. (10) (payload-deck landing) is not modelled: the
scenarios keep the payload above the deck.

Supply: pressure-compensated pump of `pump_flow_m3ps` (Table 1: 1000 l/min) into a gas
accumulator (Table 1: 1000 l), polytropic gas law p V_g^n = p_0 V_0^n (V_0 = total
volume at precharge p_0); the valve draws |Q_f| from it:

    V_g' = |Q_f| - Q_pump(p_s),   p_s = p_0 (V_0 / V_g)^n
"""
