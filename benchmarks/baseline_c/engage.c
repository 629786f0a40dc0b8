/*
 * engage.c -- hand-written C99 baseline of one stoop engagement (benchmark only).
 *
 * A straight transcription of the scalar kernel stoop.kernels.scalar._engage (with
 * the stages of stoop/physics/engagement.py, the stoop/physics modules, stoop/species.py,
 * stoop/rng.py) for the baseline stoop.model.Model(): falcon and starling of Table 4,
 * dt = 1e-4 s, t_max = 40 s, tau = 0.05 s, xi = 0.007 rad, chi = 0, PPN, sample-and-hold
 * guidance, cone near-miss rule, full dynamics, prey target, and the baseline readings
 * (docs/model.md): mode_rule "code" (one lift for both modes, the larger forward force
 * wins) and vision_noise "rate_bounded" (|eps| ~ U(0, xi tau/tau0)). Same step order,
 * same SplitMix64 streams and draw order, same Poisson jinking switches. Variants of
 * the model (other laws, continuous delay, control error, ideal dynamics, fixed targets,
 * Blasius friction, caps) are NOT implemented, except the old mode rule "paper_text"
 * (an argument, for the physics ablation of bench_kernel.py).
 *
 * It exists only so benchmarks/bench_kernel.py can report numba's ns/step as a
 * ratio to C measured in the same job. stoop itself never uses it.
 *
 * Build:  cc -O3 -march=native -o engage engage.c -lm
 * Run:    ./engage MOTION SEED STRATEGY_FILE [REPEAT [MODE_RULE [T_MAX]]]
 *   MOTION         straight | smooth | jinking
 *   SEED           scenario seed (as passed to stoop.kernel.run_batch)
 *   STRATEGY_FILE  one strategy a line: "index N altitude distance azimuth"
 *   REPEAT         timed passes over all strategies, median kept (default 3)
 *   MODE_RULE      code (default) | paper_text
 *   T_MAX          horizon in seconds (default 40)
 * Prints one JSON object on stdout: ns_per_step (wall time of the simulation loop over
 * all strategies / total steps, single thread, file parsing excluded), cpu_ns_per_step
 * (the same with the process's CPU time), steps, catch_rate, outcomes (counts per code
 * 0 catch, 1 near_miss, 2 timeout, 3 error), and per-engagement index / outcome /
 * n_steps / t_end / min_distance.
 */

#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PI 3.14159265358979323846

enum { CATCH = 0, NEAR_MISS = 1, TIMEOUT = 2, ERROR = 3 };
enum { MOTION_STRAIGHT = 0, MOTION_SMOOTH = 1, MOTION_JINKING = 2 };

/* ------------------------------------------------------------------ vectors */

typedef struct { double x, y, z; } vec3;

static inline vec3 v3(double x, double y, double z) { vec3 r = {x, y, z}; return r; }
static inline vec3 add(vec3 a, vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline vec3 sub(vec3 a, vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline vec3 scale(vec3 a, double s) { return v3(a.x * s, a.y * s, a.z * s); }
/* s a + b */
static inline vec3 axpy(double s, vec3 a, vec3 b) {
    return v3(s * a.x + b.x, s * a.y + b.y, s * a.z + b.z);
}
static inline double dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline vec3 cross(vec3 a, vec3 b) {
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline double norm(vec3 a) { return sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
static inline vec3 unit(vec3 a) { return scale(a, 1.0 / norm(a)); }
/* component of a normal to the unit vector n */
static inline vec3 reject(vec3 a, vec3 n) { return axpy(-dot(a, n), n, a); }

static inline vec3 any_perpendicular(vec3 n) {
    if (fabs(n.x) < 0.9) return unit(cross(n, v3(1.0, 0.0, 0.0)));
    return unit(cross(n, v3(0.0, 1.0, 0.0)));
}

/* rotate v about the unit vector axis by angle (Rodrigues) */
static inline vec3 rotate(vec3 v, vec3 axis, double angle) {
    double c = cos(angle), s = sin(angle);
    double k = dot(axis, v) * (1.0 - c);
    vec3 w = cross(axis, v);
    return v3(v.x * c + w.x * s + axis.x * k, v.y * c + w.y * s + axis.y * k,
              v.z * c + w.z * s + axis.z * k);
}

/* Python's min/max semantics for two floats (first kept unless strictly beaten) */
static inline double min2(double a, double b) { return b < a ? b : a; }
static inline double max2(double a, double b) { return b > a ? b : a; }

/* ---------------------------------------------------------------------- rng */

#define GAMMA UINT64_C(0x9E3779B97F4A7C15)

static inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

static inline uint64_t stream_key(uint64_t seed, uint64_t index, uint64_t stream) {
    uint64_t k = mix64(seed + GAMMA);
    k = mix64(k ^ index);
    return mix64(k ^ (stream * GAMMA));
}

/* U[0, 1) with 53 random bits */
static inline double next_uniform(uint64_t *state) {
    *state += GAMMA;
    return (double)(mix64(*state) >> 11) * (1.0 / 9007199254740992.0);
}

enum { STREAM_PREY_INIT = 1, STREAM_PREY_FORCING = 2, STREAM_VISION = 3, STREAM_CONTROL = 4 };

/* ------------------------------------------------------------------ species */

typedef struct {
    double m, S_w, AR, S_b, c_body, c_fric, v_thresh, cl_max, b_max, b_min, db;
    double L0, thrust, I_b, I_wing, I_const, I_J, lcap, rcap, rho, g;
} species;

static species pack_species(double f, double l_w, double b_max, double m, double m_w,
                            double I_b, double I_wing, double J, double S_w, double AR,
                            double theta, double S_b, double c_body, double c_fric,
                            double v_thresh, double cl_max) {
    const double g = 9.81, rho = 1.2;
    species p;
    double sh = sin(0.5 * theta);
    p.m = m;
    p.S_w = S_w;
    p.AR = AR;
    p.S_b = S_b;
    p.c_body = c_body;
    p.c_fric = c_fric;
    p.v_thresh = v_thresh;
    p.cl_max = cl_max;
    p.b_max = b_max;
    p.b_min = b_max - 2.0 * l_w;
    p.db = b_max - p.b_min;
    p.L0 = 1.7 * m * g;
    p.thrust = pow(PI, 3.0) / 16.0 * rho * (b_max * b_max) * (sh * sh) * (f * f) * (l_w * l_w);
    p.I_b = I_b;
    p.I_wing = I_wing;
    p.I_const = 0.25 * (0.098 * 0.098) * pow(m, 0.70) * m_w;
    p.I_J = 0.098 * pow(m, 0.35) * J;
    p.lcap = INFINITY; /* load_factor_cap = inf */
    p.rcap = INFINITY; /* roll_acc_cap = inf */
    p.rho = rho;
    p.g = g;
    return p;
}

/* ------------------------------------------------------------- aerodynamics */

static inline double dynamic_pressure(const species *p, double v) { return 0.5 * p->rho * v * v; }

static inline double flap_lift_limit(const species *p, double q) {
    return min2(min2(p->L0, q * p->S_w * p->cl_max), p->lcap);
}

static inline double max_lift_fraction(const species *p, double q) {
    double qsc = q * p->S_w * p->cl_max;
    if (qsc <= p->L0) return 1.0;
    return sqrt(p->L0 / qsc);
}

static inline double glide_lift_limit_uncapped(const species *p, double q) {
    return q * p->S_w * max_lift_fraction(p, q) * p->cl_max;
}

static inline double glide_lift_limit(const species *p, double q) {
    return min2(glide_lift_limit_uncapped(p, q), p->lcap);
}

/* thrust minus drag when flapping at full span (constant friction coefficient) */
static inline double flap_forward_force(const species *p, double v, double q, double lift) {
    double qs = q * p->S_w;
    double cl = qs > 0.0 ? lift / qs : 0.0;
    double clmax = p->cl_max;
    double c_torque = v > 0.0 ? min2(1.0, p->v_thresh / v) : 1.0;
    double thrust = (1.0 - cl * cl / (clmax * clmax)) * p->thrust * c_torque;
    double parasite = q * (p->c_body * p->S_b + p->c_fric * p->S_w);
    double induced = qs * cl * cl / (PI * p->AR);
    return thrust - parasite - induced;
}

static inline double glide_span(const species *p, double v, double q, double lift) {
    double b_min = p->b_min, b_max = p->b_max, db = p->db;
    if (lift <= 0.0) return b_min;
    double rv2 = p->rho * v * v;
    double c_fric = p->c_fric;
    double b;
    if (c_fric > 0.0)
        b = pow(8.0 * db * lift * lift / (PI * c_fric * p->S_w * rv2 * rv2), 1.0 / 3.0);
    else
        b = b_max;
    b = min2(min2(max2(b, b_min), b_max), b_min + db * p->L0 / lift);
    double area = p->S_w * (b - b_min) / db;
    if (area <= 0.0 || lift > q * area * p->cl_max) {
        b = b_min + db * lift / (q * p->S_w * p->cl_max);
        b = min2(max2(b, b_min), b_max);
    }
    return b;
}

static inline double glide_forward_force(const species *p, double q, double lift, double span) {
    double area = p->S_w * (span - p->b_min) / p->db;
    double c_fric = p->c_fric; /* constant friction: independent of the exposed area */
    double induced = lift > 0.0 ? lift * lift / (PI * q * span * span) : 0.0;
    return -q * p->c_body * p->S_b - q * c_fric * area - induced;
}

enum { RULE_CODE = 0, RULE_PAPER_TEXT = 1 };

/* mode_rule = "code" (the baseline): one lift L = min(L*, L_max) for both modes, the
 * larger forward force wins, ties flap (docs/model.md 4.2-4.4). Returns L, sets D. */
static inline double lift_controller_code(const species *p, double v, double lift_desired,
                                          double *forward) {
    double q = dynamic_pressure(p, v);
    double l_max = glide_lift_limit(p, q);
    double lift = min2(lift_desired, l_max);
    double df = flap_forward_force(p, v, q, lift);
    double bg = glide_span(p, v, q, lift);
    double dg = glide_forward_force(p, q, lift, bg);
    *forward = dg > df ? dg : df;
    return lift;
}

/* mode_rule = "paper_text" (the baseline until Dec 2026): flapping capped at L0, the lift
 * closer to L* wins, ties the larger forward force. Kept for the physics ablation. */
static inline double lift_controller_paper_text(const species *p, double v,
                                                double lift_desired, double *forward) {
    double q = dynamic_pressure(p, v);
    double lf_max = flap_lift_limit(p, q);
    double lg_max = glide_lift_limit(p, q);
    double lf = min2(lift_desired, lf_max);
    double lg = min2(lift_desired, lg_max);
    double df = flap_forward_force(p, v, q, lf);
    double bg = glide_span(p, v, q, lg);
    double dg = glide_forward_force(p, q, lg, bg);
    double short_f = lift_desired - lf;
    double short_g = lift_desired - lg;
    if (short_g < short_f || (short_g == short_f && dg > df)) {
        *forward = dg;
        return lg;
    }
    *forward = df;
    return lf;
}

static inline double lift_controller(const species *p, int rule, double v,
                                     double lift_desired, double *forward) {
    if (rule == RULE_PAPER_TEXT) return lift_controller_paper_text(p, v, lift_desired, forward);
    return lift_controller_code(p, v, lift_desired, forward);
}

/* L_max of the mode rule: glide's under "code", the larger of the two under "paper_text" */
static inline double max_lift(const species *p, int rule, double v) {
    double q = dynamic_pressure(p, v);
    if (rule == RULE_PAPER_TEXT) return max2(flap_lift_limit(p, q), glide_lift_limit(p, q));
    return glide_lift_limit(p, q);
}

/* weight support: L* = m |a_p|, direction *u; a_p normal to ex of a* + g e_z */
static inline double lift_demand(const species *p, vec3 a_cmd, vec3 ex, vec3 ez, vec3 *u) {
    vec3 a_s = v3(a_cmd.x, a_cmd.y, a_cmd.z + p->g);
    vec3 a_p = reject(a_s, ex);
    double n = norm(a_p);
    if (n <= 1e-9) {
        *u = ez;
        return 0.0;
    }
    *u = scale(a_p, 1.0 / n);
    return p->m * n;
}

/* a = (D ex + L ez)/m - g e_z */
static inline vec3 flight_acceleration(const species *p, double lift, double forward, vec3 ex,
                                       vec3 ez) {
    double m = p->m;
    vec3 a = axpy(forward / m, ex, scale(ez, lift / m));
    a.z -= p->g;
    return a;
}

/* --------------------------------------------------------------------- roll */

static inline double roll_inertia(const species *p, double phi) {
    return p->I_b + 2.0 * (p->I_wing * phi * phi + p->I_const + p->I_J * phi);
}

static inline double max_roll_acceleration(const species *p, double v) {
    double q = dynamic_pressure(p, v);
    double phi = max_lift_fraction(p, q);
    double b_ml = p->b_min + p->db * phi;
    double acc = glide_lift_limit_uncapped(p, q) * b_ml / (4.0 * roll_inertia(p, phi));
    return min2(acc, p->rcap);
}

/* bang-bang roll towards u; omega += acc dt; ez turned by omega dt about ex */
static inline vec3 roll_step(const species *p, double speed, vec3 ex, vec3 ez, vec3 u,
                             double *omega, double dt) {
    double gamma = atan2(dot(cross(ez, u), ex), dot(ez, u));
    double acc_max = max_roll_acceleration(p, speed);
    double s = gamma > 0.0 ? 1.0 : (gamma < 0.0 ? -1.0 : 0.0);
    double w = *omega;
    if (w * gamma > 0.0 && w * w > 2.0 * acc_max * fabs(gamma)) s = -s;
    w = w + s * acc_max * dt;
    *omega = w;
    return rotate(ez, ex, w * dt);
}

/* carry ez onto the new ex by minimal rotation */
static inline vec3 carry_frame(vec3 ez, vec3 ex) {
    vec3 w = reject(ez, ex);
    double n = norm(w);
    if (n < 1e-12) return any_perpendicular(ex);
    return scale(w, 1.0 / n);
}

/* ------------------------------------------------------------------- vision */

/* r_d + eps |r_d|, eps normal to r_d, |eps| ~ U(0, xi) (xi: the bound); always two draws */
static inline vec3 noisy_line_of_sight(vec3 r_d, double xi, uint64_t *state) {
    double u1 = next_uniform(state);
    double u2 = next_uniform(state);
    double r = norm(r_d);
    if (xi == 0.0 || r == 0.0) return r_d;
    vec3 n = scale(r_d, 1.0 / r);
    vec3 e1 = any_perpendicular(n);
    vec3 e2 = cross(n, e1);
    double mag = xi * u1 * r;
    double ang = 2.0 * PI * u2;
    vec3 eps = axpy(mag * cos(ang), e1, scale(e2, mag * sin(ang)));
    return add(r_d, eps);
}

static inline vec3 line_of_sight_rate(vec3 r_d, vec3 v_d) {
    double r2 = dot(r_d, r_d);
    if (r2 == 0.0) return v3(0.0, 0.0, 0.0);
    return scale(cross(r_d, v_d), 1.0 / r2);
}

/* --------------------------------------------------------------------- prey */

typedef struct { double c1, c2, c3, c4, c5, c6, c7, c8, c9; } prey_params;

static inline double max_normal_acceleration(const species *p, int rule, double v) {
    double a = max_lift(p, rule, v) / p->m;
    double g = p->g;
    return sqrt(max2(0.0, a * a - g * g));
}

static inline vec3 random_direction(uint64_t *state, double elev_max_deg) {
    double u1 = next_uniform(state);
    double u2 = next_uniform(state);
    double az = 2.0 * PI * u1;
    double el = elev_max_deg * (PI / 180.0) * (2.0 * u2 - 1.0);
    double ce = cos(el);
    return v3(ce * cos(az), ce * sin(az), sin(el));
}

static inline vec3 prey_forcing(const species *pp, const prey_params *c, int motion, int rule,
                                double t, double z, vec3 ex, vec3 ey, double speed,
                                vec3 heading, double side, vec3 q) {
    double a_max = max_normal_acceleration(pp, rule, speed);
    if (motion == MOTION_STRAIGHT) {
        vec3 w = axpy(-dot(heading, ex), ex, heading);
        if (dot(heading, ex) < 0.0) {
            double nw = norm(w);
            if (nw > 1e-12) w = scale(w, 1.0 / nw);
        }
        return scale(w, a_max);
    }
    if (motion == MOTION_SMOOTH) {
        vec3 h = cross(ex, v3(0.0, 0.0, 1.0));
        double nh = norm(h);
        h = nh < 1e-12 ? ey : scale(h, 1.0 / nh);
        double mag = side * pow(c->c1 * sin(c->c2 * t) + c->c1, c->c3) * a_max;
        vec3 a = scale(h, mag);
        a.z -= c->c4 * z;
        return a;
    }
    vec3 a = scale(q, c->c6 * a_max);
    a.z -= c->c7 * z;
    return a;
}

/* Eq 16 with Poisson switch times: q <- normalise(c8 q + (1 - c8) Q) at each switch in (.., t] */
static inline vec3 jink_update(vec3 q, uint64_t *state, double t, double *t_switch, double rate,
                               double c8, double c9) {
    if (*t_switch > t) return q;
    vec3 big_q = q;
    double ts = *t_switch;
    while (ts <= t) {
        big_q = random_direction(state, c9);
        double u = next_uniform(state);
        ts += -log(1.0 - u) / rate;
    }
    *t_switch = ts;
    vec3 m = axpy(c8, q, scale(big_q, 1.0 - c8));
    if (norm(m) > 1e-12) q = unit(m);
    return q;
}

/* --------------------------------------------------------------- engagement */

typedef struct {
    double dt, tau, xi, xi_time, catch_r, nm_r, nm_cos, vf0, vp0, switch_rate;
    long n_steps;
    int motion, rule;
    prey_params c;
} config;

typedef struct {
    int outcome;
    long steps;
    double t_end, min_d, t_min, vf_min, vp_min, vf_max;
} result;

static result engage(const species *fp, const species *pp, const config *cfg, double n_gain,
                     double h, double dist, double psi, uint64_t seed, uint64_t index) {
    const double dt = cfg->dt, tau = cfg->tau;
    /* vision_noise = "rate_bounded" (the baseline): |eps| ~ U(0, xi tau/tau0) (model.md 6) */
    const double xi = cfg->xi * (tau / cfg->xi_time);
    const int rule = cfg->rule;
    const double catch_r = cfg->catch_r, nm_r = cfg->nm_r, nm_cos = cfg->nm_cos;
    const double switch_rate = cfg->switch_rate, c8 = cfg->c.c8, c9 = cfg->c.c9;
    const double v_f0 = cfg->vf0;
    const long n_steps = cfg->n_steps;
    const int motion = cfg->motion;
    result res;
    res.min_d = res.t_min = res.vf_min = res.vp_min = NAN;

    uint64_t st_vis = stream_key(seed, index, STREAM_VISION);
    uint64_t st_prey = stream_key(seed, index, STREAM_PREY_FORCING);
    uint64_t st_init = stream_key(seed, index, STREAM_PREY_INIT);

    /* falcon: at (d cos psi, d sin psi, h), pointing at the prey, zero bank */
    vec3 xf = v3(dist * cos(psi), dist * sin(psi), h);
    vec3 exf, ezf, vf;
    {
        double r = norm(xf);
        vec3 ex = r > 0.0 ? scale(xf, -1.0 / r) : v3(-cos(psi), -sin(psi), 0.0);
        vec3 ey = cross(v3(0.0, 0.0, 1.0), ex);
        if (norm(ey) < 1e-12) ey = v3(-sin(psi), cos(psi), 0.0);
        ey = unit(ey);
        vec3 ez = cross(ex, ey);
        /* heading error 0: d = cos(0) ex + sin(0) ey */
        ex = unit(axpy(1.0, ex, scale(ey, 0.0)));
        ezf = carry_frame(ez, ex);
        vf = scale(ex, v_f0);
    }

    /* prey: forward uniform on the sphere, bank uniform */
    vec3 vp, ezp;
    {
        double u1 = next_uniform(&st_init);
        double u2 = next_uniform(&st_init);
        double u3 = next_uniform(&st_init);
        double cz = 2.0 * u1 - 1.0;
        double sz = sqrt(max2(0.0, 1.0 - cz * cz));
        double az = 2.0 * PI * u2;
        vec3 ex = v3(sz * cos(az), sz * sin(az), cz);
        vec3 n1 = any_perpendicular(ex);
        vec3 n2 = cross(ex, n1);
        double b = 2.0 * PI * u3;
        ezp = axpy(cos(b), n1, scale(n2, sin(b)));
        vp = scale(ex, cfg->vp0);
    }
    vec3 heading = random_direction(&st_init, 2.5);
    double side = next_uniform(&st_init) < 0.5 ? 1.0 : -1.0;
    vec3 q_jink = random_direction(&st_init, c9);
    double t_switch = -log(1.0 - next_uniform(&st_prey)) / switch_rate; /* c5 in (0, 1) */
    vec3 xp = v3(0.0, 0.0, 0.0);
    double wf = 0.0, wp = 0.0;

    /* guidance memory: first sample at t = 0, first command at t = tau */
    vec3 acmd_f = v3(0.0, 0.0, 0.0);
    vec3 rt_prev = noisy_line_of_sight(sub(xf, xp), xi, &st_vis);
    double t_prev = 0.0;
    double next_sample = tau;

    /* initial accelerations, no roll yet */
    vec3 u, af, ap;
    double ls, lf, lp, df, dp;
    exf = unit(vf);
    vec3 exp_ = norm(vp) > 0.0 ? unit(vp) : v3(1.0, 0.0, 0.0);
    ls = lift_demand(fp, acmd_f, exf, ezf, &u);
    lf = lift_controller(fp, rule, v_f0, ls, &df);
    af = flight_acceleration(fp, lf, df, exf, ezf);
    {
        vec3 acmd_p = prey_forcing(pp, &cfg->c, motion, rule, 0.0, 0.0, exp_,
                                   cross(ezp, exp_), norm(vp), heading, side, q_jink);
        ls = lift_demand(pp, acmd_p, exp_, ezp, &u);
        lp = lift_controller(pp, rule, norm(vp), ls, &dp);
        ap = flight_acceleration(pp, lp, dp, exp_, ezp);
    }

    double min_d = INFINITY;
    int armed = 0;
    double vmax2 = dot(vf, vf);
    int outcome = TIMEOUT;
    double t_end = n_steps * dt;
    long steps = n_steps;

    for (long n = 0; n < n_steps; n++) {
        double t = (double)(n + 1) * dt;
        vec3 r0 = sub(xf, xp);

        /* kick and drift */
        vec3 vfh = axpy(0.5 * dt, af, vf);
        xf = axpy(dt, vfh, xf);
        vec3 vph = axpy(0.5 * dt, ap, vp);
        xp = axpy(dt, vph, xp);
        vec3 r1 = sub(xf, xp);

        /* closest approach of the linear relative motion within the step */
        vec3 d = sub(r1, r0);
        double dd = dot(d, d), s = 0.0;
        if (dd > 0.0) s = min2(1.0, max2(0.0, -dot(r0, d) / dd));
        double d_step = norm(axpy(s, d, r0));
        if (d_step < min_d) {
            min_d = d_step;
            res.min_d = d_step;
            res.t_min = (n + s) * dt;
            res.vf_min = norm(vfh);
            res.vp_min = norm(vph);
        }
        if (d_step <= catch_r) {
            outcome = CATCH;
            t_end = (n + s) * dt;
            vf = vfh;
            vp = vph;
            steps = n + 1;
            break;
        }

        double speed_f = norm(vfh);
        exf = scale(vfh, 1.0 / speed_f);
        ezf = carry_frame(ezf, exf);

        /* vision and guidance: sample and hold, PPN */
        if (t >= next_sample - 1e-9 * dt) {
            vec3 rt = noisy_line_of_sight(r1, xi, &st_vis);
            vec3 vd = scale(sub(rt, rt_prev), 1.0 / (t - t_prev));
            vec3 lam = line_of_sight_rate(rt, vd);
            acmd_f = scale(cross(lam, vfh), n_gain);
            rt_prev = rt;
            t_prev = t;
            next_sample = (floor(t / tau + 1e-9) + 1.0) * tau;
        }

        /* falcon forces, roll, kick */
        ls = lift_demand(fp, acmd_f, exf, ezf, &u);
        lf = lift_controller(fp, rule, speed_f, ls, &df);
        ezf = roll_step(fp, speed_f, exf, ezf, u, &wf, dt);
        af = flight_acceleration(fp, lf, df, exf, ezf);
        vf = axpy(0.5 * dt, af, vfh);

        /* prey forcing, forces, roll, kick */
        double speed_p = norm(vph);
        exp_ = scale(vph, 1.0 / speed_p);
        ezp = carry_frame(ezp, exp_);
        if (motion == MOTION_JINKING)
            q_jink = jink_update(q_jink, &st_prey, t, &t_switch, switch_rate, c8, c9);
        vec3 acmd_p = prey_forcing(pp, &cfg->c, motion, rule, t, xp.z, exp_,
                                   cross(ezp, exp_), speed_p, heading, side, q_jink);
        ls = lift_demand(pp, acmd_p, exp_, ezp, &u);
        lp = lift_controller(pp, rule, speed_p, ls, &dp);
        ezp = roll_step(pp, speed_p, exp_, ezp, u, &wp, dt);
        ap = flight_acceleration(pp, lp, dp, exp_, ezp);
        vp = axpy(0.5 * dt, ap, vph);

        double total = xf.x + xf.y + xf.z + vf.x + vf.y + vf.z + ezf.x + ezf.y + ezf.z;
        total += xp.x + xp.y + xp.z + vp.x + vp.y + vp.z + ezp.x + ezp.y + ezp.z;
        if (!isfinite(total + wf + wp)) {
            outcome = ERROR;
            t_end = t;
            steps = n + 1;
            break;
        }
        double v2 = dot(vf, vf);
        if (v2 > vmax2) vmax2 = v2;

        /* near miss, cone rule */
        if (d_step < nm_r) armed = 1;
        if (armed) {
            double d_end = norm(r1);
            vec3 rel = scale(r1, -1.0); /* falcon -> prey */
            if (d_end > nm_r && -dot(rel, exf) >= nm_cos * d_end) {
                outcome = NEAR_MISS;
                t_end = t;
                steps = n + 1;
                break;
            }
        }
    }
    if (!isfinite(min_d)) outcome = ERROR;
    res.outcome = outcome;
    res.steps = steps;
    res.t_end = t_end;
    res.vf_max = sqrt(vmax2);
    return res;
}

/* --------------------------------------------------------------------- main */

static double clock_s(clockid_t clock) {
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* wall time, and the CPU time of this (single-threaded) process: on a loaded machine the
 * CPU time leaves out the time spent waiting for a core */
static double now_s(void) { return clock_s(CLOCK_MONOTONIC); }
static double cpu_s(void) { return clock_s(CLOCK_PROCESS_CPUTIME_ID); }

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(const double *x, int n) {
    double *sorted = malloc((size_t)n * sizeof *sorted);
    memcpy(sorted, x, (size_t)n * sizeof *sorted);
    qsort(sorted, (size_t)n, sizeof *sorted, cmp_double);
    double med = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    free(sorted);
    return med;
}

typedef struct { long long index; double N, h, d, psi; } strategy;

/* Skip blanks and a numpy-2 repr wrapper such as "np.float64(" ... ")" around a number. */
static const char *skip_field(const char *p) {
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == ')' || *p == ',') p++;
        if (strncmp(p, "np.", 3) != 0) return p;
        const char *q = strchr(p, '(');
        if (!q) return p;
        p = q + 1;
    }
}

/* One strategy line "index N altitude distance azimuth"; 1 on success. */
static int parse_strategy(const char *line, strategy *s) {
    char *end;
    const char *p = skip_field(line);
    s->index = strtoll(p, &end, 10);
    if (end == p) return 0;
    double *v[4] = {&s->N, &s->h, &s->d, &s->psi};
    for (int k = 0; k < 4; k++) {
        p = skip_field(end);
        *v[k] = strtod(p, &end);
        if (end == p) return 0;
    }
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 4 || argc > 7) {
        fprintf(stderr,
                "usage: %s straight|smooth|jinking SEED STRATEGY_FILE [REPEAT [MODE_RULE "
                "[T_MAX]]]\n  MODE_RULE code (default) | paper_text; T_MAX seconds (40)\n",
                argv[0]);
        return 2;
    }
    int motion;
    if (strcmp(argv[1], "straight") == 0) motion = MOTION_STRAIGHT;
    else if (strcmp(argv[1], "smooth") == 0) motion = MOTION_SMOOTH;
    else if (strcmp(argv[1], "jinking") == 0) motion = MOTION_JINKING;
    else {
        fprintf(stderr, "unknown motion %s\n", argv[1]);
        return 2;
    }
    uint64_t seed = strtoull(argv[2], NULL, 10);
    int repeat = argc >= 5 ? atoi(argv[4]) : 3;
    if (repeat < 1) repeat = 1;
    int rule = RULE_CODE;
    if (argc >= 6) {
        if (strcmp(argv[5], "code") == 0) rule = RULE_CODE;
        else if (strcmp(argv[5], "paper_text") == 0) rule = RULE_PAPER_TEXT;
        else {
            fprintf(stderr, "unknown mode rule %s (code | paper_text)\n", argv[5]);
            return 2;
        }
    }
    double t_max = argc >= 7 ? strtod(argv[6], NULL) : 40.0;
    if (!(t_max > 0.0)) {
        fprintf(stderr, "T_MAX %s: must be a number > 0\n", argv[6]);
        return 2;
    }

    FILE *f = fopen(argv[3], "r");
    if (!f) {
        perror(argv[3]);
        return 2;
    }
    size_t cap = 256, n = 0;
    strategy *strat = malloc(cap * sizeof *strat);
    strategy s;
    char line[1024];
    while (fgets(line, sizeof line, f)) {
        if (!parse_strategy(line, &s)) continue; /* blank or malformed line */
        if (n == cap) strat = realloc(strat, (cap *= 2) * sizeof *strat);
        strat[n++] = s;
    }
    fclose(f);
    result *res = malloc((n ? n : 1) * sizeof *res);
    double *runs = malloc((size_t)repeat * sizeof *runs);
    double *cpu_runs = malloc((size_t)repeat * sizeof *cpu_runs);

    /* Model() baseline: Table 4 falcon and starling, Table 3 prey constants */
    species fp = pack_species(5.1, 0.284, 0.873, 0.528, 0.032, 448.0e-6, 296.6e-6, 2501.3e-6,
                              89.7e-3, 8.49, 0.4 * PI, 4.275e-3, 0.14, 14e-3, 16.5, 1.6);
    species pp = pack_species(10.5, 0.185, 0.39, 0.070, 0.0037, 15.65e-6, 14.55e-6, 152.8e-6,
                              24.14e-3, 6.40, 0.47 * PI, 2.1e-3, 0.24, 9.35e-3, 11.62, 1.6);
    config cfg;
    cfg.dt = 1e-4;
    cfg.n_steps = (long)ceil(t_max / cfg.dt - 1e-9);
    cfg.tau = 0.05;
    cfg.xi = 0.007;
    cfg.xi_time = 0.05;
    cfg.rule = rule;
    cfg.catch_r = 0.2;
    cfg.nm_r = 5.0;
    cfg.nm_cos = cos(45.0 * (PI / 180.0));
    cfg.vf0 = 16.0;
    cfg.vp0 = 11.0;
    cfg.motion = motion;
    prey_params c = {0.7, 3.5, 0.13, 1.5, 0.008, 0.99, 1.6, 0.1, 20.0};
    cfg.c = c;
    cfg.switch_rate = -log1p(-c.c5) / 1e-4;

    long total = 0;
    for (int r = 0; r < repeat; r++) {
        double t0 = now_s(), c0 = cpu_s();
        for (size_t i = 0; i < n; i++)
            res[i] = engage(&fp, &pp, &cfg, strat[i].N, strat[i].h, strat[i].d, strat[i].psi,
                            seed, (uint64_t)strat[i].index);
        runs[r] = now_s() - t0;
        cpu_runs[r] = cpu_s() - c0;
    }
    long counts[4] = {0, 0, 0, 0};
    for (size_t i = 0; i < n; i++) {
        total += res[i].steps;
        counts[res[i].outcome]++;
    }
    double med = median(runs, repeat), cpu_med = median(cpu_runs, repeat);
    double denom = total > 0 ? (double)total : 1.0;

    printf("{\"motion\": \"%s\", \"mode_rule\": \"%s\", \"t_max\": %.17g, ", argv[1],
           rule == RULE_CODE ? "code" : "paper_text", t_max);
    printf("\"seed\": %llu, \"strategies\": %zu, \"steps\": %ld, ",
           (unsigned long long)seed, n, total);
    printf("\"ns_per_step\": %.6g, \"ns_per_step_runs\": [", 1e9 * med / denom);
    for (int r = 0; r < repeat; r++) printf("%s%.6g", r ? ", " : "", 1e9 * runs[r] / denom);
    printf("], \"cpu_ns_per_step\": %.6g, \"cpu_ns_per_step_runs\": [", 1e9 * cpu_med / denom);
    for (int r = 0; r < repeat; r++)
        printf("%s%.6g", r ? ", " : "", 1e9 * cpu_runs[r] / denom);
    printf("], \"catch_rate\": %.17g, ", n ? (double)counts[CATCH] / (double)n : 0.0);
    printf("\"outcomes\": [%ld, %ld, %ld, %ld], ", counts[0], counts[1], counts[2], counts[3]);
    printf("\"outcome_names\": [\"catch\", \"near_miss\", \"timeout\", \"error\"],\n");
    printf(" \"engagements\": {\"index\": [");
    for (size_t i = 0; i < n; i++) printf("%s%lld", i ? ", " : "", strat[i].index);
    printf("],\n  \"outcome\": [");
    for (size_t i = 0; i < n; i++) printf("%s%d", i ? ", " : "", res[i].outcome);
    printf("],\n  \"n_steps\": [");
    for (size_t i = 0; i < n; i++) printf("%s%ld", i ? ", " : "", res[i].steps);
    printf("],\n  \"t_end\": [");
    for (size_t i = 0; i < n; i++) printf("%s%.17g", i ? ", " : "", res[i].t_end);
    printf("],\n  \"min_distance\": [");
    for (size_t i = 0; i < n; i++) {
        if (isfinite(res[i].min_d)) printf("%s%.17g", i ? ", " : "", res[i].min_d);
        else printf("%snull", i ? ", " : "");
    }
    printf("]}}\n");

    free(cpu_runs);
    free(runs);
    free(res);
    free(strat);
    return 0;
}
