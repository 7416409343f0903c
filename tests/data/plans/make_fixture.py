#!/usr/bin/env python3
"""Generates tests/data/plans/peg_regrasp.plan.json: a small, physically consistent plan.

Generated files are not to be edited; to regenerate run
    python3 tests/data/plans/make_fixture.py
from the repository root (pure Python 3, no third-party modules).

Scene: MODEL.md's peg-in-hole reference (two planar fingers f1, f2 with unit links, bases
(-0.5, 0) and (0.5, 0), elbows -1 / +1, object mass 1, inertia 1, gravity [0, -9.81]) plus a
third finger f3 above on the left (elbow +1), so that a two-finger grasp (grasp_size 2) can
regrasp. The object (mass centre at (0, 1)) is a 1 m wide peg reaching from 0.2 m below its mass
centre to 1 m above it (a polygon in O; the measure does not depend on the shape, only on the
contact points). It rotates 30 deg CCW about its mass centre in 2 s with two rest-to-rest quintic
segments (0 -> 15 deg, 15 -> 30 deg). At 15 deg, f1 releases and f3 regrasps at the body point
(-0.5, 0.85), above f1.

The plan is collision-free (`regrasp replay` checks it): a symmetric 1 x 2 box would sweep its
lower right corner through f2's proximal link as it turns (its corner starts on f2's base), and
f3 with elbow -1 would reach across the peg's top with its distal link.

Every sample is consistent with MODEL.md:
  * q from the fingers' analytic IK (elbow branch), qd = J^-1 v, qdd = J^-1 (a - Jdot qd) with
    v, a the fingertip's velocity and acceleration (contact fingers follow their body-fixed
    contact point; free fingers follow a straight approach / retreat along the surface normal);
  * contact forces f_C = W# (M_O x_O'' + g_O) + E lambda, eq. (3), with lambda the value closest
    to 0 that keeps every force inside 80 % of its friction cone with a normal force >= 0.5 N;
  * tau = M_H q'' + h_H + g_H + J^T f_k per finger, eq. (2);
  * mu_T from eqs. (8)-(19) with G by central differences; the script checks the MODEL.md
    reference value (mu_T = 0.0975538) before writing anything.
"""
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "peg_regrasp.plan.json")

GRAVITY = [0.0, -9.81]
LINK = {"length": 1.0, "mass": 1.0, "inertia": 1.0, "com": 0.5}
FINGERS = [
    {"name": "f1", "base": [-0.5, 0.0], "base_angle": 0.0, "links": [LINK, LINK], "elbow": -1},
    {"name": "f2", "base": [0.5, 0.0], "base_angle": 0.0, "links": [LINK, LINK], "elbow": 1},
    {"name": "f3", "base": [-1.7, 2.1], "base_angle": 0.0, "links": [LINK, LINK], "elbow": 1},
]
OBJECT = {"mass": 1.0, "inertia": 1.0,
          "shape": {"type": "polygon", "vertices": [[-0.5, -0.2], [0.5, -0.2], [0.5, 1.0], [-0.5, 1.0]]},
          "friction": 0.8}
W1 = [20.0, 1.0, 20.0]
W2 = [1.0, 20.0, 20.0]
START = [0.0, 1.0, 0.0]
ROTATE_DEG = 30.0
SWITCH_DEG = 15.0
DURATION = 2.0
RATE = 50.0
T_SWITCH = 1.0
TASK = {
    "dimension": 2,
    "gravity": GRAVITY,
    "hand": {"fingers": FINGERS},
    "object": OBJECT,
    "weights": W1,
    "motion": {"start": START, "rotate_deg": ROTATE_DEG, "duration": DURATION},
    "phases": [{"from_deg": 0.0, "weights": W1}, {"from_deg": SWITCH_DEG, "weights": W2}],
    "grasp_size": 2,
    "initial_fingers": ["f1", "f2"],
    "planner": {"seed": 1},
}
C_F1 = [-0.5, 0.5]   # body-fixed contact points (O frame)
C_F2 = [0.5, 0.5]
C_F3 = [-0.5, 0.85]
N_IN = {"f1": [1.0, 0.0], "f2": [-1.0, 0.0], "f3": [1.0, 0.0]}  # inward normals, O frame
F_MIN = 0.5          # N, minimum normal force
CONE_SAFETY = 0.8    # use 80 % of mu
APPROACH = 0.4       # m, approach / retreat distance along the normal


# ---- small linear algebra -------------------------------------------------------------------
def zeros(r, c):
    return [[0.0] * c for _ in range(r)]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
            for i in range(len(a))]


def matvec(a, v):
    return [sum(a[i][k] * v[k] for k in range(len(v))) for i in range(len(a))]


def transpose(a):
    return [list(r) for r in zip(*a)]


def inverse(a):
    n = len(a)
    m = [list(a[i]) + [1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        if abs(m[p][c]) < 1e-12:
            raise ValueError("singular matrix")
        m[c], m[p] = m[p], m[c]
        pv = m[c][c]
        m[c] = [x / pv for x in m[c]]
        for r in range(n):
            if r != c:
                f = m[r][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c])]
    return [row[n:] for row in m]


def sym_eigenvalues(a):
    """Jacobi rotations on a small symmetric matrix."""
    a = [list(r) for r in a]
    n = len(a)
    for _ in range(100):
        off = sum(a[i][j] ** 2 for i in range(n) for j in range(n) if i != j)
        if off < 1e-30:
            break
        for p in range(n):
            for q in range(p + 1, n):
                if abs(a[p][q]) < 1e-300:
                    continue
                theta = (a[q][q] - a[p][p]) / (2 * a[p][q])
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1))
                c = 1 / math.sqrt(t * t + 1)
                s = t * c
                for k in range(n):
                    akp, akq = a[k][p], a[k][q]
                    a[k][p], a[k][q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):
                    apk, aqk = a[p][k], a[q][k]
                    a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
    return sorted((a[i][i] for i in range(n)), reverse=True)


def rot(phi, v):
    c, s = math.cos(phi), math.sin(phi)
    return [c * v[0] - s * v[1], s * v[0] + c * v[1]]


# ---- planar 2R finger (MODEL.md) ---------------------------------------------------------------
def ik(f, p):
    l1, l2 = f["links"][0]["length"], f["links"][1]["length"]
    b, beta = f["base"], f["base_angle"]
    x, y = rot(-beta, [p[0] - b[0], p[1] - b[1]])
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not -1.0 < c2 < 1.0:
        raise ValueError("unreachable fingertip %r for %s" % (p, f["name"]))
    q2 = f["elbow"] * math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return [q1, q2]


def jacobian(f, q):
    l1, l2 = f["links"][0]["length"], f["links"][1]["length"]
    t1 = f["base_angle"] + q[0]
    t12 = t1 + q[1]
    return [[-l1 * math.sin(t1) - l2 * math.sin(t12), -l2 * math.sin(t12)],
            [l1 * math.cos(t1) + l2 * math.cos(t12), l2 * math.cos(t12)]]


def jdot_qd(f, q, qd):
    l1, l2 = f["links"][0]["length"], f["links"][1]["length"]
    t1 = f["base_angle"] + q[0]
    t12 = t1 + q[1]
    w1, w12 = qd[0], qd[0] + qd[1]
    return [-l1 * w1 * w1 * math.cos(t1) - l2 * w12 * w12 * math.cos(t12),
            -l1 * w1 * w1 * math.sin(t1) - l2 * w12 * w12 * math.sin(t12)]


def mass_matrix(f, q):
    (a, b) = f["links"]
    c1, c2 = a["com"] * a["length"], b["com"] * b["length"]
    l1 = a["length"]
    cq = math.cos(q[1])
    m11 = a["inertia"] + a["mass"] * c1 * c1 + b["inertia"] + b["mass"] * (l1 * l1 + c2 * c2 + 2 * l1 * c2 * cq)
    m12 = b["inertia"] + b["mass"] * (c2 * c2 + l1 * c2 * cq)
    m22 = b["inertia"] + b["mass"] * c2 * c2
    return [[m11, m12], [m12, m22]]


def coriolis(f, q, qd):
    (a, b) = f["links"]
    k = b["mass"] * a["length"] * b["com"] * b["length"] * math.sin(q[1])
    return [-k * (2 * qd[0] * qd[1] + qd[1] * qd[1]), k * qd[0] * qd[0]]


def gravity_torque(f, q):
    """g_H = dV/dq, V = -sum m_i gravity . p_ci."""
    (a, b) = f["links"]
    c1, c2, l1 = a["com"] * a["length"], b["com"] * b["length"], a["length"]
    t1 = f["base_angle"] + q[0]
    t12 = t1 + q[1]
    d1 = [-math.sin(t1), math.cos(t1)]
    d12 = [-math.sin(t12), math.cos(t12)]
    g = GRAVITY
    dot = lambda u: g[0] * u[0] + g[1] * u[1]
    g2 = -b["mass"] * c2 * dot(d12)
    g1 = -a["mass"] * c1 * dot(d1) - b["mass"] * (l1 * dot(d1) + c2 * dot(d12))
    return [g1, g2]


def finger(name):
    return next(f for f in FINGERS if f["name"] == name)


# ---- grasp matrices and the measure (eqs. 1-19) -------------------------------------------------
def grasp_terms(x, contacts):
    """contacts: [(finger, body point)]. Returns J, W_O^T, W, W#, E, q per finger."""
    phi = x[2]
    qs, jb = [], []
    wot = []
    for f, r in contacts:
        rr = rot(phi, r)
        tip = [x[0] + rr[0], x[1] + rr[1]]
        q = ik(f, tip)
        qs.append(q)
        jb.append(jacobian(f, q))
        wot.append([1.0, 0.0, -rr[1]])
        wot.append([0.0, 1.0, rr[0]])
    n = 2 * len(contacts)
    J = zeros(n, n)
    for k, jk in enumerate(jb):
        for i in range(2):
            for j in range(2):
                J[2 * k + i][2 * k + j] = jk[i][j]
    W = transpose(wot)
    Wp = matmul(transpose(W), inverse(matmul(W, transpose(W))))
    P = matmul(Wp, W)
    best = None
    for i in range(n):
        e = [(1.0 if r == i else 0.0) - P[r][i] for r in range(n)]
        nrm = math.sqrt(sum(v * v for v in e))
        if best is None or nrm > best[0]:
            best = (nrm, [v / nrm for v in e])
    E = [[v] for v in best[1]]  # planar, two contacts: null(W) is one-dimensional
    return J, wot, W, Wp, E, qs


def g_sys(x, contacts):
    J, _, _, Wp, _, qs = grasp_terms(x, contacts)
    gO = [-OBJECT["mass"] * GRAVITY[0], -OBJECT["mass"] * GRAVITY[1], 0.0]
    gH = []
    for (f, _), q in zip(contacts, qs):
        gH += gravity_torque(f, q)
    return [a + b for a, b in zip(gH, matvec(matmul(transpose(J), Wp), gO))]


def mu_T(x, contacts, weights):
    J, wot, W, Wp, E, qs = grasp_terms(x, contacts)
    n = len(J)
    MH = zeros(n, n)
    for k, ((f, _), q) in enumerate(zip(contacts, qs)):
        mk = mass_matrix(f, q)
        for i in range(2):
            for j in range(2):
                MH[2 * k + i][2 * k + j] = mk[i][j]
    MO = [[OBJECT["mass"], 0, 0], [0, OBJECT["mass"], 0], [0, 0, OBJECT["inertia"]]]
    left = [[a + b for a, b in zip(r1, r2)] for r1, r2 in
            zip(matmul(matmul(MH, inverse(J)), wot), matmul(matmul(transpose(J), Wp), MO))]
    right = matmul(transpose(J), E)
    Msys = [l + r for l, r in zip(left, right)]
    Lam = inverse(Msys)[:3]                       # eq. (8)
    h = 1e-5                                      # central differences: error ~h^2
    G = zeros(n, 3)
    for j in range(3):
        xp, xm = list(x), list(x)
        xp[j] += h
        xm[j] -= h
        gp, gm = g_sys(xp, contacts), g_sys(xm, contacts)
        for i in range(n):
            G[i][j] = (gp[i] - gm[i]) / (2 * h)
    mLG = [[-v for v in r] for r in matmul(Lam, G)]
    blocks, M = [], Lam
    for _ in range(3):                            # eq. (13), n = 3 blocks; S = I (mass centre)
        blocks.append(M)
        M = matmul(mLG, M)
    N = [sum((b[i] for b in blocks), []) for i in range(3)]
    NT = [[weights[i] * v for v in N[i]] for i in range(3)]   # eq. (17)
    ev = sym_eigenvalues(matmul(NT, transpose(NT)))
    sv = [math.sqrt(max(e, 0.0)) for e in ev]
    return sv[-1] / sv[0], sv                     # eq. (19)


def contact_forces(x, xdd, contacts):
    """f_C = W# (M_O x'' + g_O) + E lambda (eq. 3), lambda closest to 0 inside the safe cones."""
    _, _, _, Wp, E, _ = grasp_terms(x, contacts)
    m, I = OBJECT["mass"], OBJECT["inertia"]
    rhs = [m * xdd[0] - m * GRAVITY[0], m * xdd[1] - m * GRAVITY[1], I * xdd[2]]
    fp = matvec(Wp, rhs)
    e = [r[0] for r in E]
    mu = CONE_SAFETY * OBJECT["friction"]
    lo, hi = -1e9, 1e9
    for k, (f, _) in enumerate(contacts):
        nn = rot(x[2], N_IN[f["name"]])
        tt = [-nn[1], nn[0]]
        a = [fp[2 * k], fp[2 * k + 1]]
        d = [e[2 * k], e[2 * k + 1]]
        dot = lambda u, v: u[0] * v[0] + u[1] * v[1]
        # c + s * lambda >= 0 for: fn - F_MIN, mu fn - ft, mu fn + ft
        for c, s in ((dot(a, nn) - F_MIN, dot(d, nn)),
                     (mu * dot(a, nn) - dot(a, tt), mu * dot(d, nn) - dot(d, tt)),
                     (mu * dot(a, nn) + dot(a, tt), mu * dot(d, nn) + dot(d, tt))):
            if abs(s) < 1e-12:
                if c < 0:
                    raise ValueError("no feasible internal force")
            elif s > 0:
                lo = max(lo, -c / s)
            else:
                hi = min(hi, -c / s)
    if lo > hi:
        raise ValueError("no feasible internal force at x = %r" % x)
    lam = min(max(0.0, lo), hi)
    return [fp[i] + e[i] * lam for i in range(len(fp))]


# ---- timing law and fingertip paths -----------------------------------------------------------
def quintic(t, t0, t1):
    """s, s', s'' of the rest-to-rest quintic from t0 to t1 (clamped outside)."""
    if t <= t0:
        return 0.0, 0.0, 0.0
    if t >= t1:
        return 1.0, 0.0, 0.0
    T = t1 - t0
    u = (t - t0) / T
    s = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
    sd = (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4) / T
    sdd = (60 * u - 180 * u ** 2 + 120 * u ** 3) / (T * T)
    return s, sd, sdd


def object_state(t):
    a, b = math.radians(SWITCH_DEG), math.radians(ROTATE_DEG - SWITCH_DEG)
    if t < T_SWITCH:
        s, sd, sdd = quintic(t, 0.0, T_SWITCH)
        phi, w, al = a * s, a * sd, a * sdd
    else:
        s, sd, sdd = quintic(t, T_SWITCH, DURATION)
        phi, w, al = a + b * s, b * sd, b * sdd
    return [START[0], START[1], START[2] + phi], [0.0, 0.0, w], [0.0, 0.0, al]


def body_point_motion(x, xd, xdd, r):
    rr = rot(x[2], r)
    w, al = xd[2], xdd[2]
    p = [x[0] + rr[0], x[1] + rr[1]]
    v = [xd[0] - w * rr[1], xd[1] + w * rr[0]]
    a = [xdd[0] - al * rr[1] - w * w * rr[0], xdd[1] + al * rr[0] - w * w * rr[1]]
    return p, v, a


def line_motion(p0, direction, dist, t, t0, t1):
    s, sd, sdd = quintic(t, t0, t1)
    return ([p0[i] + s * dist * direction[i] for i in range(2)],
            [sd * dist * direction[i] for i in range(2)],
            [sdd * dist * direction[i] for i in range(2)])


def joint_motion(f, p, v, a):
    q = ik(f, p)
    Jinv = inverse(jacobian(f, q))
    qd = matvec(Jinv, v)
    jd = jdot_qd(f, q, qd)
    qdd = matvec(Jinv, [a[0] - jd[0], a[1] - jd[1]])
    return q, qd, qdd


def main():
    f1, f2, f3 = (finger(n) for n in ("f1", "f2", "f3"))
    # MODEL.md reference value first: a wrong measure must not produce a fixture.
    ref, sv = mu_T([0.0, 1.0, 0.0], [(f1, C_F1), (f2, C_F2)], W1)
    assert abs(ref - 0.0975538) < 1e-6, ref
    assert all(abs(a - b) < 1e-3 for a, b in zip(sv, [121.164, 13.5275, 11.8200])), sv

    x_sw, _, _ = object_state(T_SWITCH)
    out_f3 = [-v for v in rot(x_sw[2], N_IN["f3"])]
    c3_sw = body_point_motion(x_sw, [0, 0, 0], [0, 0, 0], C_F3)[0]
    approach_start = [c3_sw[i] + APPROACH * out_f3[i] for i in range(2)]
    out_f1 = [-v for v in rot(x_sw[2], N_IN["f1"])]
    c1_sw = body_point_motion(x_sw, [0, 0, 0], [0, 0, 0], C_F1)[0]

    names = [f["name"] for f in FINGERS]
    joint_names = ["%s/q%d" % (n, k) for n in names for k in (1, 2)]
    samples = []
    count = int(round(DURATION * RATE))
    for k in range(count + 1):
        t = k / RATE
        x, xd, xdd = object_state(t)
        phase1 = t < T_SWITCH
        holding = [(f1, C_F1), (f2, C_F2)] if phase1 else [(f2, C_F2), (f3, C_F3)]
        weights = W1 if phase1 else W2
        fc = contact_forces(x, xdd, holding)
        forces = {}
        for i, (f, _) in enumerate(holding):
            forces[f["name"]] = [fc[2 * i], fc[2 * i + 1]]
        transit = []
        q, qd, qdd, tau = [], [], [], []
        for f in FINGERS:
            n = f["name"]
            if n in forces:
                r = next(rr for g, rr in holding if g["name"] == n)
                p, v, a = body_point_motion(x, xd, xdd, r)
            elif n == "f3":   # approach: straight towards the regrasp point, 0.3 s .. switch
                p, v, a = line_motion(approach_start, [-u for u in out_f3], APPROACH, t, 0.3, T_SWITCH)
                if 0.3 < t < T_SWITCH:
                    transit.append(n)
            else:             # f1 retreats along the outward normal after the release
                p, v, a = line_motion(c1_sw, out_f1, APPROACH, t, T_SWITCH, T_SWITCH + 0.7)
                if T_SWITCH <= t < T_SWITCH + 0.7:
                    transit.append(n)
            qi, qdi, qddi = joint_motion(f, p, v, a)
            Mi, hi, gi = mass_matrix(f, qi), coriolis(f, qi, qdi), gravity_torque(f, qi)
            taui = [a_ + b_ + c_ for a_, b_, c_ in zip(matvec(Mi, qddi), hi, gi)]
            if n in forces:   # eq. (2): tau = M q'' + h + g + J^T f
                jt = matvec(transpose(jacobian(f, qi)), forces[n])
                taui = [a_ + b_ for a_, b_ in zip(taui, jt)]
            q += qi
            qd += qdi
            qdd += qddi
            tau += taui
        mu, _ = mu_T(x, holding, weights)
        cf = [{"finger": f["name"], "force": forces[f["name"]],
               "normal": rot(x[2], N_IN[f["name"]])} for f, _ in holding]
        s = {"t": t, "pose": x, "q": q, "qd": qd, "qdd": qdd, "tau": tau,
             "contact_forces": cf, "mu_T": mu}
        if transit:
            s["transit"] = transit
        samples.append(s)

    before, _ = mu_T(x_sw, [(f1, C_F1), (f2, C_F2)], W1)
    after, _ = mu_T(x_sw, [(f2, C_F2), (f3, C_F3)], W2)
    mus = [s["mu_T"] for s in samples]
    plan = {
        "format": "regrasp-plan/1",
        "task": TASK,
        "joint_names": joint_names,
        "events": [{"t": T_SWITCH, "phi_deg": SWITCH_DEG, "release": "f1", "regrasp": "f3",
                    "contact": C_F3, "mu_T_before": before, "mu_T_after": after}],
        "phases": [
            {"t_start": 0.0, "t_end": T_SWITCH, "fingers": ["f1", "f2"], "contacts": [C_F1, C_F2],
             "weights": W1},
            {"t_start": T_SWITCH, "t_end": DURATION, "fingers": ["f2", "f3"],
             "contacts": [C_F2, C_F3], "weights": W2},
        ],
        "samples": samples,
        "summary": {
            "min_mu_T": min(mus), "mean_mu_T": sum(mus) / len(mus), "planning_seconds": 0.0,
            "regrasps": 1, "duration": DURATION, "sample_rate": RATE, "status": "fixture",
            "planner": {"generator": "tests/data/plans/make_fixture.py",
                        "note": "generated, do not edit; to regenerate run "
                                "python3 tests/data/plans/make_fixture.py"},
        },
    }
    tmp = OUT + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(plan, fh, indent=1, allow_nan=False)
        fh.write("\n")
    os.replace(tmp, OUT)
    print("wrote %s: %d samples, mu_T in [%.4f, %.4f], event %.4f -> %.4f"
          % (OUT, len(samples), min(mus), max(mus), before, after))


if __name__ == "__main__":
    main()
