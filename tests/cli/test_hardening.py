"""Hardening, round two: each case of docs/hardening.md's table, as a case through the
real command line in a subprocess. The row number is in each test's name (``row05`` …); the
smaller cases at the end. docs/hardening.md has the table with each case's exit code and what the
log holds after it."""
from __future__ import annotations

import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from tests.helpers.cli_run import DEFAULT_BALL, REPO, default_sigint, env_for, golfsim

pytestmark = pytest.mark.slow        # subprocess drives, optimisations: the full suite only (README)

SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


def _edited_fmu(src: str, dst: Path, edit=None, extra: dict[str, bytes] | None = None) -> Path:
    """A copy of a built FMU with its modelDescription edited and/or members added."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as z:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml" and edit is not None:
                data = edit(data.decode()).encode()
            z.writestr(item, data)
        for name, data in (extra or {}).items():
            z.writestr(name, data)
    return dst


def _vr(xml: str, name: str) -> str:
    return re.search(rf'name="{re.escape(name)}" valueReference="(\d+)"', xml).group(1)


def _swap_references(a: str, b: str):
    def edit(xml: str) -> str:
        va, vb = _vr(xml, a), _vr(xml, b)
        xml = xml.replace(f'name="{a}" valueReference="{va}"', f'name="{a}" valueReference="@@"')
        xml = xml.replace(f'name="{b}" valueReference="{vb}"', f'name="{b}" valueReference="{va}"')
        return xml.replace(f'name="{a}" valueReference="@@"', f'name="{a}" valueReference="{vb}"')
    return edit


def _logs(tmp_path: Path) -> list[Path]:
    return sorted((tmp_path / "logs").glob("*.mcap")) if (tmp_path / "logs").is_dir() else []


# ---------------------------------------------------------------------------------------------
# rows 5 and 6: checkpoints verified

OPT = ("optimize", "--workers", "1", "--no-log", "--quiet", "--x0", "current")


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    """A real checkpoint: 6 evaluations of the pattern search from the current swing."""
    d = tmp_path_factory.mktemp("ckpt")
    r = golfsim(d, *OPT, "--max-evals", "6", "--out", str(d / "r.toml"))
    assert r.code == 0, r.err
    return d / "r.ckpt.json"


def _resume(tmp_path: Path, ckpt: Path):
    out = tmp_path / f"{ckpt.stem}-result.toml"
    return golfsim(tmp_path, *OPT, "--max-evals", "8", "--out", str(out), "--resume", "--checkpoint", str(ckpt))


def _edit_line(src: Path, dst: Path, k: int, change) -> Path:
    lines = src.read_text().split("\n")
    lines[k] = change(lines[k], json.loads(lines[0])["fingerprint"])
    dst.write_text("\n".join(lines))
    return dst


def _redigest(e: dict, fp: str) -> str:
    from golfsim.orchestration.optimize.checkpoint import digest
    e["digest"] = digest(fp, e["x"], e["result"])
    return json.dumps(e)


def test_row05_a_checkpoint_resumes_only_as_written(tmp_path, checkpoint):
    assert _resume(tmp_path, checkpoint).code == 0            # the control: the untouched checkpoint resumes

    def claim_9999(line, fp):
        e = json.loads(line)
        e["result"]["objective_m"] = 9999.0
        return json.dumps(e)
    _resume(tmp_path, _edit_line(checkpoint, tmp_path / "a.json", 1, claim_9999)).one_line_error(
        "line 2", "digest does not match")

    # the digest recomputed (it is no secret): the best point is re-evaluated and does not give 9999 m
    def claim_9999_redigested(line, fp):
        e = json.loads(line)
        e["result"]["objective_m"] = 9999.0
        return _redigest(e, fp)
    line = _resume(tmp_path, _edit_line(checkpoint, tmp_path / "b.json", 1, claim_9999_redigested)).one_line_error(
        "does not reproduce", "recorded objective_m = 9999")
    # the re-evaluated objective is the one the untouched line holds (evaluations are deterministic)
    true_obj = json.loads(checkpoint.read_text().split("\n")[1])["result"]["objective_m"]
    assert f"re-evaluated {true_obj!r}" in line

    def nan_objective(line, fp):
        e = json.loads(line)
        e["result"]["objective_m"] = float("nan")
        return _redigest(e, fp)
    _resume(tmp_path, _edit_line(checkpoint, tmp_path / "c.json", 2, nan_objective)).one_line_error(
        "line 3", "objective_m = nan")

    def outside_bounds(line, fp):
        e = json.loads(line)
        e["x"][0] = 5.0               # golfer.torso_t_on's bounds are [-0.1, 0.1] s (orchestration/optimize/problem.toml)
        return _redigest(e, fp)
    _resume(tmp_path, _edit_line(checkpoint, tmp_path / "d.json", 2, outside_bounds)).one_line_error(
        "line 3", "x[0] = 5 is outside its bounds")


@pytest.mark.parametrize("bad, needle", [
    ('{"x": "abc", "result": {}, "digest": ""}', "x must be a list of 11 finite numbers"),
    ("[]", "not an evaluation line"),
    ("[" * 100000, "nested too deeply"),
    ("not json at all", "is not JSON"),
])
def test_row06_malformed_checkpoint_lines_are_one_line_exit_2(tmp_path, checkpoint, bad, needle):
    ckpt = _edit_line(checkpoint, tmp_path / "bad.json", 2, lambda line, fp: bad)
    _resume(tmp_path, ckpt).one_line_error("line 3", needle)


def test_row06_a_last_line_cut_short_by_a_crash_is_redone(tmp_path, checkpoint):
    text = checkpoint.read_text()
    (tmp_path / "cut.json").write_text(text + text.split("\n")[1][:40])      # no newline: a crash mid-write
    assert _resume(tmp_path, tmp_path / "cut.json").code == 0


# ---------------------------------------------------------------------------------------------
# row 7: FMU archives have a maximum unpacked size and file count

def test_row07_a_zip_bomb_fmu_is_refused_before_extracting(tmp_path, fmu_path):
    from golfsim.cosim.fmu import MAX_UNPACKED_BYTES
    bomb = tmp_path / "bomb.fmu"
    chunk_n, chunk = 18, bytes(64 * 2**20)              # 18 x 64 MiB = 1.125 GiB of zeros, ~1.2 MB deflated
    with zipfile.ZipFile(fmu_path("ball_flight")) as zin, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        for item in zin.infolist():
            z.writestr(item, zin.read(item.filename))
        with z.open("resources/zeros.bin", "w", force_zip64=True) as f:
            for _ in range(chunk_n):
                f.write(chunk)
    assert bomb.stat().st_size < 5 * 2**20
    total = sum(i.file_size for i in zipfile.ZipFile(bomb).infolist())
    assert total > MAX_UNPACKED_BYTES
    r = golfsim(tmp_path, "swing", "--fmu", f"ball_flight={bomb}")
    r.one_line_error(f"{total:,} bytes", f"{MAX_UNPACKED_BYTES:,}")
    cache = tmp_path / "cache" / "golfsim" / "fmu-unpacked"
    assert not any(p.name.startswith("bomb") for p in cache.iterdir()) if cache.is_dir() else True


def test_row07_too_many_files_are_refused(tmp_path, fmu_path):
    from golfsim.cosim.fmu import MAX_MEMBERS
    many = _edited_fmu(fmu_path("ball_flight"), tmp_path / "many.fmu",
                       extra={f"resources/f{i}.txt": b"" for i in range(MAX_MEMBERS + 1)})
    golfsim(tmp_path, "swing", "--fmu", f"ball_flight={many}").one_line_error("files", f"{MAX_MEMBERS:,}")


# ---------------------------------------------------------------------------------------------
# row 8: --params, .ssv and references are regular files of sensible size

def test_row08_deep_nesting_is_bad_input(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text("[golfer]\nhub_height = " + "[" * 5000 + "\n")
    golfsim(tmp_path, "swing", "--params", str(f)).one_line_error("nested too deeply")
    s = tmp_path / "deep.ssv"
    s.write_text(f'<ssv:ParameterSet xmlns:ssv="{SSV_NS}" version="1.0" name="p">' + "<a>" * 5000 + "</a>" * 5000
                 + "</ssv:ParameterSet>")
    r = golfsim(tmp_path, "swing", "--params", str(s))
    assert r.code == 2 and "Traceback" not in r.err, r.err


def test_row08_a_link_to_dev_zero_and_a_fifo_are_refused_at_once(tmp_path):
    link = tmp_path / "zero.toml"
    link.symlink_to("/dev/zero")
    golfsim(tmp_path, "swing", "--params", str(link)).one_line_error("character device", "not a regular file")
    fifo = tmp_path / "pipe.ssv"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    golfsim(tmp_path, "swing", "--params", str(fifo), timeout=30).one_line_error("FIFO", "not a regular file")
    assert time.monotonic() - t0 < 30
    big = tmp_path / "big.toml"
    from golfsim.cosim.safefile import MAX_INPUT_BYTES
    with open(big, "wb") as f:
        f.truncate(MAX_INPUT_BYTES + 1)              # sparse: no disk used
    golfsim(tmp_path, "swing", "--params", str(big)).one_line_error(f"{MAX_INPUT_BYTES:,} bytes")


# ---------------------------------------------------------------------------------------------
# row 9: Booleans are refused for Real parameters

def test_row09_a_boolean_for_a_real_parameter_is_refused_before_the_run(tmp_path):
    t = tmp_path / "p.toml"
    t.write_text("[club]\nhead_mass = true\n")
    golfsim(tmp_path, "swing", "--params", str(t)).one_line_error("club.head_mass = true is a Boolean", "Real")
    s = tmp_path / "p.ssv"
    s.write_text(f'<ssv:ParameterSet xmlns:ssv="{SSV_NS}" version="1.0" name="p"><ssv:Parameters>'
                 '<ssv:Parameter name="club.head_mass"><ssv:Boolean value="true"/></ssv:Parameter>'
                 "</ssv:Parameters></ssv:ParameterSet>")
    golfsim(tmp_path, "swing", "--params", str(s)).one_line_error("club.head_mass = true is a Boolean", "Real")
    assert not _logs(tmp_path)                     # refused before the run: no log


# ---------------------------------------------------------------------------------------------
# row 10: the club kernel's cross-parameter limit

def test_row10_n_bend_plus_n_twist_over_the_kernel_limit_is_refused_before_the_run(tmp_path):
    header = (REPO / "fmus" / "common" / "club_dynamics.h").read_text()
    max_q = int(re.search(r"#define CLUB_MAX_Q (\d+)", header).group(1))      # the kernel's own arrays
    r = golfsim(tmp_path, "swing", "--set", "club.n_bend=11", "--set", "club.n_twist=22")
    r.one_line_error("2 n_bend + n_twist = 44", f"maximum of {max_q}")
    assert not _logs(tmp_path)
    # at the limit it is accepted (2*11 + 2 = 24): the check is not stricter than the kernel
    ok = golfsim(tmp_path, "swing", "--set", "club.n_bend=11", "--set", "club.n_twist=2", "--ball-position",
                 DEFAULT_BALL, "--json", timeout=600)
    assert "2 n_bend + n_twist" not in ok.err


# ---------------------------------------------------------------------------------------------
# row 11: Ctrl-C during start-up

def test_row11_ctrl_c_during_start_up_is_one_line_exit_130(tmp_path):
    rng = random.Random(11)
    env = env_for(tmp_path)
    for delay in sorted(rng.uniform(0.05, 0.5) for _ in range(5)):
        p = subprocess.Popen(preexec_fn=default_sigint, args=[sys.executable, "-m", "golfsim.orchestration.cli.main", "swing"], cwd=tmp_path, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert "Traceback" not in err, (delay, err)
        if p.returncode != 0:                   # 0: it finished before the signal (a warm start)
            assert p.returncode == 130 and len(err.strip().splitlines()) == 1, (delay, p.returncode, err)
            assert "interrupted" in err


# ---------------------------------------------------------------------------------------------
# row 13: a relative XDG_CACHE_HOME

def test_row13_relative_xdg_cache_home_is_refused_naming_the_variable(tmp_path):
    r = golfsim(tmp_path, "swing", env=env_for(tmp_path, XDG_CACHE_HOME="relative/cache"))
    r.one_line_error("XDG_CACHE_HOME='relative/cache' is a relative path")
    assert not (tmp_path / "relative").exists()


# ---------------------------------------------------------------------------------------------
# row 15: validate

@pytest.fixture(scope="module")
def run_log(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("run")
    r = golfsim(d, "swing", "--ball-position", DEFAULT_BALL, "--log", str(d / "run.mcap"), "--json")
    assert r.code == 0, r.err
    run = d / "run.mcap"
    run.with_suffix(".json").write_text(r.out)
    return run


def _carry_m(run: Path) -> float:
    return json.loads(run.with_suffix(".json").read_text())["carry_m"]


def test_row15_validate_refuses_non_finite_references_and_duplicates(tmp_path, run_log):
    ref = tmp_path / "ref.csv"
    ref.write_text("name,value\ncarry,inf\n")
    golfsim(tmp_path, "validate", str(run_log), "--reference", str(ref)).one_line_error("'carry'", "not a finite")
    ref.write_text("name,value,atol\ncarry,137,nan\n")
    golfsim(tmp_path, "validate", str(run_log), "--reference", str(ref)).one_line_error("atol nan")
    ref.write_text("name,value\ncarry,137\ncarry,138\n")
    golfsim(tmp_path, "validate", str(run_log), "--reference", str(ref)).one_line_error("'carry' is given twice")
    series = tmp_path / "series.csv"
    series.write_text("time,ball_flight.r[1],ball_flight.r[1]\n0,0,0\n1,1,1\n")
    golfsim(tmp_path, "validate", str(run_log), "--reference", str(series)).one_line_error("appears more than once")
    series.write_text("time,ball_flight.r[1]\n0,0\n1,nan\n")
    golfsim(tmp_path, "validate", str(run_log), "--reference", str(series)).one_line_error("not a finite number")
    golfsim(tmp_path, "validate", str(run_log), "--reference", str(ref), "--rtol", "inf").one_line_error("finite")


def test_row15_validate_compares_units_converting_where_it_can(tmp_path, run_log):
    carry_m = _carry_m(run_log)
    ref = tmp_path / "ref.csv"
    # our carry in feet (1 ft = 0.3048 m exactly, NIST SP 811): converted back, it passes at rtol 1e-9 (the
    # CSV keeps 17 digits; the conversion's rounding is ~1e-16)
    ref.write_text(f"name,value,unit\ncarry,{carry_m / 0.3048!r},ft\n")
    r = golfsim(tmp_path, "validate", str(run_log), "--reference", str(ref), "--rtol", "1e-9")
    assert r.code == 0 and r.out.startswith("PASS"), (r.out, r.err)
    # the same number, claimed to be metres, is 3.28 times ours: fails (exit 1), not silently passes
    ref.write_text(f"name,value,unit\ncarry,{carry_m / 0.3048!r},m\n")
    assert golfsim(tmp_path, "validate", str(run_log), "--reference", str(ref)).code == 1
    # a unit of another dimension is refused as bad input
    ref.write_text(f"name,value,unit\ncarry,{carry_m!r},kg\n")
    golfsim(tmp_path, "validate", str(run_log), "--reference", str(ref)).one_line_error("'kg'", "'m'")


# ---------------------------------------------------------------------------------------------
# row 16: value references checked against the binary where the contract can see them

def test_row16_a_reference_the_binary_does_not_have_is_refused_before_the_run(tmp_path, fmu_path):
    bad = _edited_fmu(fmu_path("ball_flight"), tmp_path / "vr.fmu",
                      lambda xml: re.sub(r'(name="apex" valueReference=")\d+', r"\g<1>99999", xml))
    golfsim(tmp_path, "swing", "--fmu", f"ball_flight={bad}").one_line_error("apex", "value reference 99999")
    assert not _logs(tmp_path)


def test_row16_swapped_references_are_caught_where_an_initial_fact_differs(tmp_path, fmu_path):
    # r[2] (the ball's height: launch_r[2] at launch) swapped with carry (0 at launch)
    bad = _edited_fmu(fmu_path("ball_flight"), tmp_path / "swap.fmu", _swap_references("r[2]", "carry"))
    golfsim(tmp_path, "swing", "--fmu", f"ball_flight={bad}").one_line_error("carry = ", "at launch, not 0")


def test_row16_what_a_contract_cannot_catch_carry_and_lateral_swapped(tmp_path, fmu_path):
    """Documented limit (docs/hardening.md): carry and lateral are both 0 at launch, same unit, no
    invariant between them; the swap runs and reports the lateral as the carry. Validation against a
    reference is what finds it."""
    bad = _edited_fmu(fmu_path("ball_flight"), tmp_path / "swap2.fmu", _swap_references("carry", "lateral"))
    r = golfsim(tmp_path, "swing", "--fmu", f"ball_flight={bad}", "--ball-position", DEFAULT_BALL, "--json")
    assert r.code == 0, r.err
    ours = golfsim(tmp_path, "swing", "--ball-position", DEFAULT_BALL, "--json")
    assert abs(r.json["carry_m"] - ours.json["lateral_m"]) < 1e-9     # the same simulation, the two read swapped


# ---------------------------------------------------------------------------------------------
# smaller cases

def test_digit_separators_are_not_numbers(tmp_path):
    golfsim(tmp_path, "swing", "--set", "club.head_mass=0_2").one_line_error("'0_2' is not a number")
    golfsim(tmp_path, "flight", "--ball-speed", "6_0").one_line_error("'6_0' is not a number")


def test_log_force_does_not_write_through_a_symlink(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    link = tmp_path / "link.mcap"
    link.symlink_to(target)
    golfsim(tmp_path, "swing", "--log", str(link), "--force").one_line_error("symbolic link")
    assert target.read_text() == "keep me"


def test_a_toml_with_a_byte_order_mark_says_so(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf[club]\nhead_mass = 0.2\n")
    golfsim(tmp_path, "swing", "--params", str(f)).one_line_error("byte-order mark")


# ---------------------------------------------------------------------------------------------
# row 4: SIGTERM to golfsim optimize

@pytest.mark.parametrize("workers, delays", [("1", (1.0, 2.2, 3.1, 4.4)), ("2", (7.0, 9.5))])
def test_row04_sigterm_to_optimize_exits_143_and_the_checkpoint_resumes(tmp_path, workers, delays):
    """The segfault: a second SIGTERM while the main thread waited for the threads still running
    FMUs let it return and free those FMUs under them. Two signals 50 ms apart at each moment."""
    env = env_for(tmp_path)
    for k, delay in enumerate(delays):
        out = tmp_path / f"r{k}.toml"
        p = subprocess.Popen([sys.executable, "-m", "golfsim.orchestration.cli.main", *OPT, "--workers", workers, "--starts", "1",
                              "--max-evals", "400", "--out", str(out)], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        p.send_signal(signal.SIGTERM)
        time.sleep(0.05)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=120)
        assert p.returncode == 143, (delay, p.returncode, err)
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        assert "terminated" in err
        ckpt = out.with_suffix(".ckpt.json")
        if "saved the checkpoint" in err:
            r = golfsim(tmp_path, *OPT, "--workers", "1", "--starts", "1", "--max-evals", "30", "--out",
                        str(tmp_path / f"resumed{k}.toml"), "--resume", "--checkpoint", str(ckpt))
            assert r.code != 2, r.err           # the checkpoint verifies (its best point reproduces)


# ---------------------------------------------------------------------------------------------
# row 12: the log's file system is full

def _file_size_limit(n_bytes: int):
    """In the child: files may not grow beyond n_bytes (EFBIG, as a full disk gives ENOSPC)."""
    def apply():
        import resource
        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)     # the write fails instead of killing the process
    return apply


def _read_quietly(path: Path):
    import warnings

    from golfsim.cosim.mcap_log import read_log
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_log(path)
    return log, [str(w.message) for w in caught]


@pytest.mark.parametrize("fraction", [0.005, 0.2, 0.7, 0.995])
def test_row12_a_full_log_file_system_is_one_line_exit_1_and_the_log_keeps_the_error(tmp_path, fraction):
    full = tmp_path / "full.mcap"
    assert golfsim(tmp_path, "swing", "--ball-position", DEFAULT_BALL, "--log", str(full)).code == 0   # warms the cache
    limit = int(full.stat().st_size * fraction)
    log = tmp_path / "cut.mcap"
    cmd = [sys.executable, "-m", "golfsim.orchestration.cli.main", "swing", "--ball-position", DEFAULT_BALL, "--log", str(log)]
    p = subprocess.run(cmd, cwd=tmp_path, env=env_for(tmp_path), capture_output=True, text=True, timeout=120,
                       preexec_fn=_file_size_limit(limit))
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "cannot be written" in p.stderr and "File too large" in p.stderr
    assert log.stat().st_size <= limit
    run, damage = _read_quietly(log)
    if "closed with an error record" in p.stderr:
        assert not damage                       # closed: DataEnd and Footer written
        assert run.metadata["error"]["message"].startswith("the log cannot be")
    else:                                        # no room even for the record: readable up to its last chunk
        assert damage and "truncated" in damage[0]


def test_row12_enospc_on_a_small_tmpfs(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (not root); the file-size-limit cases above cover the same path")
    try:
        r = golfsim(tmp_path, "swing", "--ball-position", DEFAULT_BALL, env=env_for(tmp_path, GOLFSIM_LOG_DIR=str(mnt)))
        assert r.code == 1
        line = r.one_line("No space left on device", "closed with an error record")
        log = Path(re.search(r"the log (\S+) cannot", line).group(1))
        run, damage = _read_quietly(log)
        assert not damage and run.errors and "No space left on device" in run.errors[0].message
        assert max(t.time[-1] for t in run.signals.values()) > 0.0      # what fitted is kept
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


# ---------------------------------------------------------------------------------------------
# rows 2 and 3: a third-party FMU that crashes or hangs runs out of process

#: the ball-flight model with one line added to its derivatives, past 1 s of flight (the strike
#: search flies every candidate beyond that): a null-pointer store, or a loop that never ends
_BAD_FLIGHTS = {"ball_crash": "if (t > 1.0) { volatile int *null_p = (volatile int *)0; *null_p = 1; }",
                "ball_hang": "if (t > 1.0) { volatile int spin = 1; while (spin) { } }"}


@pytest.fixture(scope="module")
def bad_flights(tmp_path_factory) -> dict[str, Path]:
    """The crashing and the hanging flight FMU, built by the project's builder from a copy of fmus/ball_flight."""
    import shutil

    from golfsim.fmus.build import FMUS_DIR, build_fmu
    root = tmp_path_factory.mktemp("badmodels")
    shutil.copytree(FMUS_DIR / "common", root / "common")
    out = {}
    for name, code in _BAD_FLIGHTS.items():
        shutil.copytree(FMUS_DIR / "ball_flight", root / name)
        toml = root / name / "model.toml"
        toml.write_text(toml.read_text().replace('name = "ball_flight"', f'name = "{name}"', 1))
        c = root / name / "model.c"
        assert c.read_text().count("    (void)t;\n") == 1
        c.write_text(c.read_text().replace("    (void)t;\n", f"    {code}\n", 1))
        out[name] = build_fmu(name, out_dir=root / "build", models_dir=root)
    return out


def _closed_log_with_error(tmp_path: Path):
    logs = _logs(tmp_path)
    assert len(logs) == 1, logs
    run, damage = _read_quietly(logs[0])
    assert not damage, damage                                  # closed, not cut
    assert run.errors, "no error record"
    assert max(t.time[-1] for t in run.signals.values()) > 0.30    # the swing up to the strike zone is kept (impact 0.311 s)
    return run


def test_row02_a_flight_fmu_that_segfaults_is_one_line_exit_1_with_the_error_logged(tmp_path, bad_flights):
    r = golfsim(tmp_path, "swing", "--fmu", f"ball_flight={bad_flights['ball_crash']}")
    assert r.code == 1, (r.code, r.err)
    r.one_line("died (SIGSEGV)", "fmi2DoStep")
    run = _closed_log_with_error(tmp_path)
    assert "SIGSEGV" in run.errors[0].message


def test_row02_in_process_the_same_fmu_takes_the_run_down(tmp_path, bad_flights):
    """The control: --fmu-isolation none is what the review observed (killed by SIGSEGV, no record)."""
    r = golfsim(tmp_path, "swing", "--fmu", f"ball_flight={bad_flights['ball_crash']}", "--fmu-isolation", "none")
    assert r.code == -signal.SIGSEGV


def test_row03_a_hanging_fmu_is_stopped_by_its_watchdog(tmp_path, bad_flights):
    t0 = time.monotonic()
    r = golfsim(tmp_path, "swing", "--fmu", f"ball_flight={bad_flights['ball_hang']}",
                env=env_for(tmp_path, GOLFSIM_FMU_CALL_TIMEOUT_S="2"))
    assert r.code == 1
    r.one_line("did not return within 2 s", "fmi2DoStep")
    assert time.monotonic() - t0 < 60
    assert "did not return" in _closed_log_with_error(tmp_path).errors[0].message


@pytest.mark.parametrize("sig, code, kind", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_row03_ctrl_c_and_sigterm_stop_a_run_whose_fmu_hangs(tmp_path, bad_flights, sig, code, kind):
    env = env_for(tmp_path)                          # the default watchdog (10 s) does not fire first
    p = subprocess.Popen(preexec_fn=default_sigint, args=[sys.executable, "-m", "golfsim.orchestration.cli.main", "swing", "--fmu",
                          f"ball_flight={bad_flights['ball_hang']}"], cwd=tmp_path, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(5.0)                                  # well into the hang (the search flies past 1 s at once)
    assert p.poll() is None
    t0 = time.monotonic()
    p.send_signal(sig)
    _, err = p.communicate(timeout=30)
    assert p.returncode == code, err
    assert time.monotonic() - t0 < 3.0                # not after the watchdog
    assert err.strip() == f"golfsim swing: {kind}"
    assert _closed_log_with_error(tmp_path).errors[0].kind == "interrupted"
    left = subprocess.run(["pgrep", "-f", f"golfsim.cosim.fmu_proxy {bad_flights['ball_hang']}"], capture_output=True, text=True)
    assert not left.stdout.strip(), "the FMU's process outlived the run"


def test_an_fmu_out_of_process_gives_the_same_drive(tmp_path, fmu_path):
    """The proxy changes where the FMU runs, not what it computes: bit-identical carry."""
    import shutil
    third = tmp_path / "third_party_flight.fmu"           # a copy outside our build folder: isolated by default
    shutil.copy(fmu_path("ball_flight"), third)
    # a swapped FMU integrates with its own defaults (drive/system.py drop_integrator_settings): the
    # golf system's flight tolerances are given to it here, so that both runs compute the same
    same = ["--set", "ball_flight.solver_rtol=1e-8", "--set", "ball_flight.solver_atol=1e-8"]
    a = golfsim(tmp_path, "swing", "--fmu", f"ball_flight={third}", *same, "--ball-position", DEFAULT_BALL, "--json")
    b = golfsim(tmp_path, "swing", "--ball-position", DEFAULT_BALL, "--json")
    assert a.code == 0 and b.code == 0, a.err + b.err
    assert a.json["carry_m"] == b.json["carry_m"] and a.json["apex_m"] == b.json["apex_m"]


# ---------------------------------------------------------------------------------------------
# row 14: the step kernel's library is verified by hash

def test_row14_another_library_in_the_step_kernels_place_is_not_called(tmp_path, fmu_path):
    """The compiled step is built at install time into the package (golfsim.cosim._step_kernel) and
    checked when loaded: another valid shared library in its place (an FMU's binary, no cs_step, no
    source digest) is not called: a warning and the Python step, the same drive; with
    GOLFSIM_STEP_KERNEL=c one line naming why, exit 2."""
    with zipfile.ZipFile(fmu_path("oscillator")) as z:
        other = z.read(next(n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so")))
    fake = tmp_path / "_step_kernel.so"
    fake.write_bytes(other)
    code = ("import sys; from golfsim.cosim import native; native.library_path = lambda: __import__('pathlib').Path("
            f"{str(fake)!r}); from golfsim.orchestration.cli.main import main; "
            f"sys.exit(main(['swing', '--ball-position', {DEFAULT_BALL!r}, '--json']))")
    r = golfsim(tmp_path, python=[sys.executable, "-c", code], env=env_for(tmp_path, GOLFSIM_STEP_KERNEL="auto"))
    assert r.code == 0, r.err
    assert "stepping in Python" in r.err and "Traceback" not in r.err
    ref = golfsim(tmp_path, "swing", "--ball-position", DEFAULT_BALL, "--json", env=env_for(tmp_path))
    assert r.json["carry_m"] == ref.json["carry_m"]          # the Python step is the same algorithm, bit for bit
    r = golfsim(tmp_path, python=[sys.executable, "-c", code], env=env_for(tmp_path, GOLFSIM_STEP_KERNEL="c"))
    assert r.code == 2 and "Traceback" not in r.err
    r.one_line("GOLFSIM_STEP_KERNEL=c")


# ---------------------------------------------------------------------------------------------
# row 1: every phase logged live

#: runs `golfsim swing` and SIGKILLs it at a chosen moment of a chosen phase, after writing what had
#: been simulated by then (the logged master's time) and when each sample reached the logger (the
#: wall clock as the logger's sample returned, and the sample's time) to a side file: the test's own
#: record, not the log's
_KILL_HARNESS = r'''
import json, os, signal, sys, time
phase, at, note = os.environ["KILL_PHASE"], float(os.environ["KILL_AT"]), os.environ["KILL_NOTE"]
import golfsim.cosim.master as cm
import golfsim.cosim.mcap_log as ml
import golfsim.orchestration.drive.session as d
import golfsim.orchestration.drive.evaluate as ev
state = {"phase": "swing", "n": 0, "t": 0.0}
samples = []

def die():
    with open(note, "w") as f:
        json.dump({"phase": state["phase"], "t_sim": state["t"], "samples": samples,
                   "wall_kill": time.perf_counter()}, f)
    os.kill(os.getpid(), signal.SIGKILL)

sample0 = ml.McapLogger.on_sample
def on_sample(self, t, k, values):
    sample0(self, t, k, values)
    samples.append((time.perf_counter(), t, self._comps[k].name))
ml.McapLogger.on_sample = on_sample
samples0 = ml.McapLogger.on_samples        # a compiled run's block (Master.run_steps): all at once
def on_samples(self, times, blocks):
    samples0(self, times, blocks)
    w = time.perf_counter()
    for t in times.tolist():
        samples.extend((w, t, self._comps[k].name) for k, _ in blocks)
ml.McapLogger.on_samples = on_samples

step0 = cm.Master._step                     # the one step both Master.step and Master.advance take
def step(self, *a, **k):
    r = step0(self, *a, **k)
    if self.observers:                      # the drive's logged master (the search's has none)
        state["t"] = self.time
        if state["phase"] == phase != "search" and self.time >= at:
            die()
    return r
cm.Master._step = step
run0 = cm.Master.run_steps                  # the swing's compiled runs: the kill after a run
def run_steps(self, *a, **k):
    r = run0(self, *a, **k)
    if self.observers:
        state["t"] = self.time
        if state["phase"] == phase != "search" and self.time >= at:
            die()
    return r
cm.Master.run_steps = run_steps
def counted(f0):                            # a candidate's evaluation (objective: the search's loop)
    def f(self, *a, **k):
        state["phase"] = "search"
        state["n"] += 1
        if phase == "search" and state["n"] >= at:
            die()
        return f0(self, *a, **k)
    return f
ev.LaunchEvaluator.evaluate = counted(ev.LaunchEvaluator.evaluate)
ev.LaunchEvaluator.objective = counted(ev.LaunchEvaluator.objective)
imp0, fl0 = d.run_impact, d.run_flight
def run_impact(*a, **k):
    state["phase"] = "impact"
    return imp0(*a, **k)
def run_flight(*a, **k):
    state["phase"] = "flight"
    return fl0(*a, **k)
d.run_impact, d.run_flight = run_impact, run_flight
from golfsim.orchestration.cli.main import main
sys.exit(main(sys.argv[1:]))
'''

_RNG = random.Random(20)
# the default drive's timeline (F, docs/golfer.md §13.8, its swing re-optimised under the cut band): the swing
# runs to ~0.314 s, the impact phase from the last sample before the face meets the ball (0.3114 s) through the
# impact at 0.31149 s to 0.33149 s (measured)
_KILLS = ([("swing", round(_RNG.uniform(0.05, 0.31), 4)) for _ in range(3)]
          + [("search", _RNG.randint(1, 30)) for _ in range(2)]
          + [("impact", round(_RNG.uniform(0.3114, 0.3314), 4)) for _ in range(2)]
          + [("flight", round(_RNG.uniform(0.4, 5.0), 3)) for _ in range(2)])


@pytest.mark.parametrize("phase, at", _KILLS)
def test_row01_a_sigkill_in_any_phase_loses_at_most_50_ms_of_computation(tmp_path, phase, at):
    """The promise (cosim/mcap_log.py): a chunk is closed at most max_unsaved_s (50 ms) of wall-clock
    time after its first sample, so a SIGKILL loses only samples the logger received within the last
    50 ms before it. (It was 10 ms of simulated time, a chunk per sample in the flight's 50 ms steps
    and 145 chunks a drive; docs/performance.md.)"""
    from golfsim.cosim.mcap_log import McapLogger
    bound_s = McapLogger.__init__.__kwdefaults__["max_unsaved_s"]
    script = tmp_path / "kill_harness.py"
    script.write_text(_KILL_HARNESS)
    note, log = tmp_path / "note.json", tmp_path / "run.mcap"
    env = env_for(tmp_path, KILL_PHASE=phase, KILL_AT=str(at), KILL_NOTE=str(note))
    p = subprocess.run([sys.executable, str(script), "swing", "--log", str(log)], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == -signal.SIGKILL, p.stderr
    simulated = json.loads(note.read_text())
    assert simulated["phase"] == phase
    run, damage = _read_quietly(log)
    assert damage                                   # cut by the kill: the readers say so and read what is there
    comp = "ball_flight" if phase == "flight" else "club"
    # (a flight of 90 steps takes a few ms: a kill in it may find none of them in the file yet)
    logged_to = float(run.signals[comp].time[-1]) if comp in run.signals else -math.inf
    samples = []          # the run's final history: a replay from an earlier time supersedes what followed it
    for w, t, c in simulated["samples"]:
        if c == comp:
            while samples and samples[-1][1] >= t:
                samples.pop()
            samples.append((w, t))
    walls = sorted({w for w, _, _ in simulated["samples"]})
    last_wall, gap = walls[-1], walls[-1] - walls[-2]
    # every sample the logger had received bound_s before its last one is in the file, give or take
    # the last delivery's interval (a chunk closes at the next sample of a later instant; a compiled
    # run's samples arrive together, as one block, and the logger checks its clock at the block's
    # end) and 2 ms (what the logger does after its clock read, a batch's encoding, and the harness's
    # own clock read)
    due = [t for w, t in samples if w <= last_wall - bound_s - gap - 0.002]
    if due:
        assert logged_to >= max(due), (phase, at, logged_to, max(due))
    # and what is logged is the run's own: times never beyond what was simulated
    assert logged_to <= simulated["t_sim"] + 1e-12


def test_a_run_refused_before_it_simulated_anything_leaves_no_log(tmp_path):
    # n_bend = 100 passes the command line and is refused by the club FMU at initialisation (exit 2)
    golfsim(tmp_path, "swing", "--set", "club.n_bend=100").one_line_error("n_bend = 100", "[1, 11]")
    assert not _logs(tmp_path)
    # a refused run that simulated the swing (no legal ball) keeps it, with the error
    r = golfsim(tmp_path, "swing", "--set", "golfer.hub_height=1.5")
    r.one_line_error("no legal ball position")
    (log,) = _logs(tmp_path)
    run, _ = _read_quietly(log)
    assert run.errors and len(run.signals["club"].time) > 100


def test_row16_golfsim_check_asks_the_binary_too(tmp_path, fmu_path):
    bad = _edited_fmu(fmu_path("ball_flight"), tmp_path / "vr.fmu",
                      lambda xml: re.sub(r'(name="apex" valueReference=")\d+', r"\g<1>99999", xml))
    r = golfsim(tmp_path, "check", str(bad), "--as", "ball_flight")
    assert r.code == 2 and "value reference 99999" in r.out, r.out
    ok = golfsim(tmp_path, "check", fmu_path("ball_flight"), "--as", "ball_flight")
    assert ok.code == 0 and "binary:" in ok.out
