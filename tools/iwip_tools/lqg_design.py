"""Design the LQG yardstick's gains from a calibration's model (python-control).

The model and the state are those of firmware/core/lqg_f32.h: x = (e, e', ew, d)
(the angle and rate errors about the reference, the wheel speed against the
reference's own, a disturbance acceleration), v = C2 - C2_ff,

    e'' = a e - v / I + d,   ew' = -a e + (1/I + 1/i2) v - d,   d' = noise,

discretised with a zero-order hold at the calibration's te_s (control.c2d).
- LQR: control.dlqr on the (e, e', ew) part, weights by Bryson's rule: Q =
  diag(1/e_max², 1/rate_max², 1/wheel_max²), R = 1/c2_max². The small weight on
  the wheel speed (wheel_max large) keeps the wheel bounded by a slow lean, as
  the HOSM's momentum loop does, rather than fighting the tracking.
- Kalman: control.dlqe on the whole state with y = (e, ew), process noise
  std per period (e, e', ew, d) and measurement noise std (angle, wheel speed);
  the firmware uses the filtered-estimate gain M = P C' (C P C' + R)^-1 (P the
  a-priori covariance; dlqe's predictor gain is Ad M, checked).

`--write` replaces the calibration file's [lqg] section (or appends it) with
the gains and a comment naming the weights; `--check` exits 1 if the file's
gains are not those of its model and of the weights its comment names (a stale
design after a change of [model] or te_s). Run it again after changing the model.
"""
from __future__ import annotations

import argparse
import re
import sys

import numpy as np

KEYS = ["k_e", "k_rate", "k_wheel", "kd", "m_e_e", "m_e_w", "m_rate_e", "m_rate_w", "m_wheel_e",
        "m_wheel_w", "m_dist_e", "m_dist_w"]
DEFAULTS = {"e_max": 0.003, "rate_max": 0.2, "wheel_max": 30.0, "c2_max": 0.05,
            "q_e": 1e-6, "q_rate": 1e-4, "q_wheel": 1e-3, "q_dist": 0.05,
            "r_angle": 5e-4, "r_wheel": 0.09, "kd": 1.0}
HEAD = "# LQG yardstick gains: written by tools/iwip_tools/lqg_design.py from [model] and te_s"


def read_ini(path: str) -> dict[tuple[str, str], str]:
    vals: dict[tuple[str, str], str] = {}
    sec = ""  # keys before the first section (none in a calibration)
    for line in open(path, encoding="utf-8"):
        s = line.strip()
        if not s or s[0] in "#;":
            continue
        m = re.fullmatch(r"\[([a-z_]+)\]", s)
        if m:
            sec = m.group(1)
            continue
        k, _, v = s.partition("=")
        vals[(sec, k.strip())] = v.split(";")[0].strip()
    return vals


def design(inertia: float, i2: float, mlg: float, te: float, w: dict) -> dict[str, float]:
    import control

    a = mlg / inertia
    A = np.array([[0, 1, 0, 0], [a, 0, 0, 1], [-a, 0, 0, -1], [0, 0, 0, 0]], dtype=float)
    B = np.array([[0], [-1 / inertia], [1 / inertia + 1 / i2], [0]], dtype=float)
    C = np.array([[1, 0, 0, 0], [0, 0, 1, 0]], dtype=float)
    sysd = control.c2d(control.ss(A, B, C, np.zeros((2, 1))), te, "zoh")
    Ad, Bd = np.asarray(sysd.A), np.asarray(sysd.B)
    Q = np.diag([1 / w["e_max"] ** 2, 1 / w["rate_max"] ** 2, 1 / w["wheel_max"] ** 2])
    R = np.array([[1 / w["c2_max"] ** 2]])
    K, _, _ = control.dlqr(Ad[:3, :3], Bd[:3], Q, R)
    QN = np.diag([w["q_e"] ** 2, w["q_rate"] ** 2, w["q_wheel"] ** 2, w["q_dist"] ** 2])
    RN = np.diag([w["r_angle"] ** 2, w["r_wheel"] ** 2])
    L, P, _ = control.dlqe(Ad, np.eye(4), C, QN, RN)
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + RN)
    assert np.allclose(np.asarray(L), Ad @ M, rtol=1e-6, atol=1e-9), "dlqe gain is not Ad M"
    K = np.asarray(K).ravel()
    return {"k_e": K[0], "k_rate": K[1], "k_wheel": K[2], "kd": w["kd"],
            "m_e_e": M[0, 0], "m_e_w": M[0, 1], "m_rate_e": M[1, 0], "m_rate_w": M[1, 1],
            "m_wheel_e": M[2, 0], "m_wheel_w": M[2, 1], "m_dist_e": M[3, 0], "m_dist_w": M[3, 1]}


def section(gains: dict[str, float], w: dict) -> str:
    weights = ", ".join(f"{k} {v:g}" for k, v in w.items())
    return "\n".join(["[lqg]", HEAD, f"# weights: {weights}",
                      *[f"{k} = {gains[k]:.9g}" for k in KEYS]]) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="iwip-lqg-design", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="exit status (docs/exit-status.md): 0 done (--check: the "
                                       "gains are current), 1 --check: stale gains, 2 usage\n"
                                       "error or a calibration file that cannot be read.")
    p.add_argument("calibration", help="a calibration file, e.g. firmware/config/cubli.ini")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--write", action="store_true", help="rewrite the file's [lqg] section")
    g.add_argument("--check", action="store_true",
                   help="exit 1 if the file's [lqg] gains are not this design's")
    for k, v in DEFAULTS.items():
        p.add_argument(f"--{k.replace('_', '-')}", type=float, default=v, metavar="X",
                       help=f"(default {v:g})")
    a = p.parse_args(argv)
    w = {k: getattr(a, k) for k in DEFAULTS}
    if not all(v > 0 for k, v in w.items() if k != "kd"):
        p.error("every weight must be > 0")
    try:
        ini = read_ini(a.calibration)
        text = open(a.calibration, encoding="utf-8").read()
    except OSError as e:
        print(f"iwip-lqg-design: {a.calibration}: {e.strerror}", file=sys.stderr)
        return 2
    try:
        model = [float(ini[("model", k)]) for k in ("inertia_kgm2", "wheel_inertia_kgm2", "mlg_nm")]
        te = float(ini.get(("law", "te_s"), "0.005"))
    except (KeyError, ValueError) as e:
        print(f"iwip-lqg-design: {a.calibration}: [model] incomplete or not a number: {e}",
              file=sys.stderr)
        return 2
    if a.check:
        # the weights the file's gains were designed with (its '# weights:' line)
        m = re.search(r"^# weights: (.*)$", text, re.M)
        if m:
            for item in m.group(1).split(","):
                k, _, val = item.strip().partition(" ")
                if k in w:
                    w[k] = float(val)
    inertia, i2, mlg = model
    gains = design(inertia, i2, mlg, te, w)
    if a.check:
        bad = []
        for k in KEYS:
            have = ini.get(("lqg", k))
            if have is None or not np.isclose(float(have), gains[k], rtol=1e-6, atol=1e-12):
                bad.append(f"{k} = {have} (design: {gains[k]:.9g})")
        if bad:
            print(f"iwip-lqg-design: {a.calibration}: stale [lqg] gains: " + "; ".join(bad),
                  file=sys.stderr)
            return 1
        return 0
    new = section(gains, w)
    if not a.write:
        sys.stdout.write(new)
        return 0
    pat = re.compile(r"^\[lqg\]\n(?:(?!\[).*\n?)*", re.M)
    text = pat.sub(new + "\n", text, count=1) if pat.search(text) else text.rstrip("\n") + "\n\n" + new
    with open(a.calibration, "w", encoding="utf-8") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
