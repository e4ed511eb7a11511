"""The processor-in-the-loop plumbing: vectors recorded by `mil --pil-vec`,
the host replay, and the target image's handling of bad input."""
import os
import re
import struct
import subprocess

import pytest

from conftest import BUILD, ROOT, run_mil

# the contract's numbers, from its one source
_VEC_H = open(os.path.join(ROOT, "firmware/port/cortex-m/pil_vec.h")).read()


def _define(name):
    return int(re.search(rf"#define {name} (\w+?)u?\b", _VEC_H).group(1), 0)


HDR_WORDS, VERSION = _define("PIL_HDR_WORDS"), _define("PIL_VEC_VERSION")
EV_WORDS, OUT_WORDS = _define("PIL_EV_WORDS"), _define("PIL_OUT_WORDS")
CFG_WORDS = 42  # CTRL_F32_CFG_FIELDS (firmware/core/ctrl_f32.h); also checked by test_calib.c


def host(name):
    p = os.path.join(BUILD, "cross", "host", name)
    if not os.path.exists(p):
        pytest.fail(f"{p} is not built; run 'make pil'")
    return p


def record(tmp_path, *args):
    vec = tmp_path / "v.vec"
    run_mil("paper_sine", "--pil-vec", str(vec), *args)
    return vec


def test_vector_layout(tmp_path):
    b = record(tmp_path).read_bytes()
    magic, version, arith, ncfg = struct.unpack_from("<4I", b)
    assert (magic, version, arith, ncfg) == (0x56505749, VERSION, 0, CFG_WORDS)
    base = 4 * (HDR_WORDS + CFG_WORDS)
    assert (len(b) - base) % (4 * EV_WORDS) == 0
    events = [struct.unpack_from(f"<{EV_WORDS}I", b, base + 4 * EV_WORDS * k)
              for k in range((len(b) - base) // (4 * EV_WORDS))]
    kinds = [e[0] & 0xFF for e in events]
    assert kinds[0] == 1 and kinds.count(1) == 1  # one reset, with the first sample
    assert kinds.count(2) == 1400                 # then every 5 ms step of 7 s
    steps = [e for e in events if e[0] & 0xFF == 2]
    # the realistic plant: every period has its angle and its motor status
    assert all(e[0] & (1 << 8) for e in steps) and all(e[0] & (1 << 9) for e in steps)
    # the wheel speed is recorded as the bus carried it (0.002 rad/s): it swings
    w = [struct.unpack("<i", struct.pack("<I", e[2]))[0] * 0.002 for e in steps]
    assert max(w) > 30.0 and min(w) < 30.0
    fixed = record(tmp_path, "--set", "calib.arithmetic=fixed").read_bytes()
    assert struct.unpack_from("<I", fixed, 8)[0] == 1


def test_host_replay_matches_itself_and_rejects_bad_vectors(tmp_path):
    vec = record(tmp_path)
    out1, out2 = tmp_path / "a.out", tmp_path / "b.out"
    for o in (out1, out2):
        r = subprocess.run([host("pil_f32"), str(vec), str(o)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    assert out1.read_bytes() == out2.read_bytes()
    assert len(out1.read_bytes()) == 1400 * OUT_WORDS * 4
    # the fixed replay refuses a float vector: one line, exit 3, no result left
    bad = tmp_path / "bad.out"
    r = subprocess.run([host("pil_q31"), str(vec), str(bad)], capture_output=True, text=True)
    assert r.returncode == 3 and "other arithmetic" in r.stderr and not bad.exists()
    b = vec.read_bytes()
    for name, data, msg in [("magic", b"XXXX" + b[4:], "bad magic"),
                            ("short", b[:40], "truncated"),
                            ("odd", b[:-4], "truncated")]:
        p = tmp_path / f"{name}.vec"
        p.write_bytes(data)
        r = subprocess.run([host("pil_f32"), str(p), str(bad)], capture_output=True, text=True)
        assert r.returncode == 3 and msg in r.stderr, (name, r.stderr)
        assert not bad.exists()
    r = subprocess.run([host("pil_f32"), str(tmp_path / "none.vec"), str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 3 and "none.vec" in r.stderr


def test_target_image_reports_a_missing_vector(tmp_path):
    elf = os.path.join(BUILD, "cross", "m4f", "pil_f32.elf")
    r = subprocess.run(["timeout", "60", "qemu-system-arm", "-M", "mps2-an386", "-nographic",
                        "-monitor", "none", "-kernel", elf, "-semihosting-config",
                        "enable=on,target=native,arg=pil,arg=missing.vec,arg=out.bin"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
    assert "cannot open the vector" in r.stdout + r.stderr


def test_mil_pil_vec_unwritable_is_exit_3(tmp_path):
    r, _ = run_mil("paper_sine", "--pil-vec", str(tmp_path / "no" / "dir.vec"), check=False)
    assert r.returncode == 3 and "cannot create PIL vector" in r.stderr
    assert not os.path.exists(os.path.join(ROOT, "trace.part"))
