#!/usr/bin/env python3
"""Runs every command of README.md as written, in a fresh clone of this repository.

Each ```sh block of the README is preceded by a directive saying how its lines are checked:

    <!-- readme-check: exits [timeout=S] -->       each line exits 0 within S s (default 900)
    <!-- readme-check: serves [timeout=S] -->      each line is a server: within S s (default 600)
        it prints "serving on http://HOST:PORT"; GET / answers 200 with HTML when it serves the
        web bundle (--web, or scripts/run.sh); GET /api/sessions answers 200; after SIGTERM it
        is gone within 10 s. `--bind 127.0.0.1:0` is appended unless the line has a --bind.
    <!-- readme-check: skip REASON -->             not run; the reason is printed

A ```sh block without a directive (or a ```bash / ```shell one) is an error. The blocks run in
README order, in one clone of the committed HEAD (uncommitted changes are not in it), whose
`target` is a link to this checkout's, so nothing is built from scratch; `.tools/`
and `tests/browser/node_modules` are copied in (hard links where possible).

Usage: scripts/readme-check.py [--list] [--keep] [README]
"""
import os, re, shutil, signal, subprocess, sys, tempfile, threading, time, urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DIRECTIVE = re.compile(r"^<!--\s*readme-check:\s*(exits|serves|skip)\b(.*?)\s*-->\s*$")
FENCE = re.compile(r"^```(\S*)\s*$")
SERVING = re.compile(r"serving on http://([^\s/]+)")


def blocks(readme):
    """[(line number, kind, options or reason, [command lines])]; raises ValueError on a bad block."""
    lines = open(readme, encoding="utf-8").read().splitlines()
    out, i, errors = [], 0, []
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        lang, start = m.group(1), i + 1
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        body = [l.strip() for l in lines[i + 1:j] if l.strip() and not l.strip().startswith("#")]
        i = j + 1
        if lang in ("bash", "shell", "console", "shell-session"):
            errors.append(f"README line {start}: a ```{lang} block: shell commands go in ```sh blocks")
            continue
        if lang != "sh":
            continue
        d = DIRECTIVE.match(lines[start - 2]) if start >= 2 else None
        if not d:
            errors.append(f"README line {start}: a ```sh block without a <!-- readme-check: ... --> line above it")
            continue
        for l in body:
            if l.endswith("\\"):
                errors.append(f"README line {start}: `{l}` continues on the next line: one command per line")
        kind, rest = d.group(1), d.group(2).strip()
        if kind == "skip":
            if not rest:
                errors.append(f"README line {start}: `skip` needs a reason")
            out.append((start, kind, rest, body))
            continue
        opts = dict(kv.split("=", 1) for kv in rest.split() if "=" in kv)
        bad = [kv for kv in rest.split() if not kv.startswith("timeout=") or not kv[8:].isdigit()]
        if bad:
            errors.append(f"README line {start}: unknown option {bad[0]!r} (only timeout=SECONDS)")
        out.append((start, kind, int(opts.get("timeout", 900 if kind == "exits" else 600)), body))
    if errors:
        raise ValueError("\n".join(errors))
    return out


def copy_tree(src, dst):
    """Hard-linked copy of src at dst (a plain copy where links are refused)."""
    if os.path.isdir(src):
        if subprocess.run(["cp", "-al", src, dst], stderr=subprocess.DEVNULL).returncode != 0:
            shutil.rmtree(dst, ignore_errors=True)
            shutil.copytree(src, dst, symlinks=True)


def clone(work):
    repo = os.path.join(work, "iacs")
    # safe.directory: a checkout owned by another user than the one running the check.
    subprocess.run(["git", "-c", f"safe.directory={ROOT}", "clone", "--quiet", ROOT, repo], check=True)
    target = os.path.join(ROOT, "target")
    os.makedirs(target, exist_ok=True)
    os.symlink(target, os.path.join(repo, "target"))
    copy_tree(os.path.join(ROOT, ".tools"), os.path.join(repo, ".tools"))
    copy_tree(os.path.join(ROOT, "tests/browser/node_modules"), os.path.join(repo, "tests/browser/node_modules"))
    # Cargo finds `target` through the link; no CARGO_TARGET_DIR, so that scripts that choose
    # their own folder under it (build-web.sh: target/web-build) choose the one test.sh filled.
    env = {k: v for k, v in os.environ.items() if k != "CARGO_TARGET_DIR"}
    return repo, env


def start(cmd, repo, env, log):
    """The command in its own process group, stdout and stderr into `log`."""
    return subprocess.Popen(["bash", "-c", cmd], cwd=repo, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)


def kill_group(p, sig):
    try:
        os.killpg(p.pid, sig)
    except ProcessLookupError:
        pass


def group_alive(p):
    p.poll()
    try:
        os.killpg(p.pid, 0)
        return True
    except ProcessLookupError:
        return False


def check_exits(cmd, timeout, repo, env, log):
    p = start(cmd, repo, env, log)
    try:
        rc = p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_group(p, signal.SIGKILL)
        p.wait()
        return f"still running after {timeout} s"
    kill_group(p, signal.SIGKILL)  # anything it left behind
    return None if rc == 0 else f"exit status {rc}"


def get(url):
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, b""
    except OSError as e:
        return None, str(e).encode()


def check_serves(cmd, timeout, repo, env, log):
    if "--bind" not in cmd:
        cmd += " --bind 127.0.0.1:0"
    p = start(cmd, repo, env, log)
    try:
        deadline, addr = time.time() + timeout, None
        while addr is None and time.time() < deadline and p.poll() is None:
            time.sleep(1)
            with open(log.name, encoding="utf-8", errors="replace") as f:
                m = SERVING.search(f.read())
            addr = m and m.group(1)
        if addr is None:
            return "exited before serving" if p.poll() is not None else f"no 'serving on' line in {timeout} s"
        print(f"      serving on {addr}", flush=True)
        if "--web" in cmd or "run.sh" in cmd:
            status, body = get(f"http://{addr}/")
            if status != 200 or b"<html" not in body.lower():
                return f"GET / answered {status} {body[:80]!r}, not an HTML page"
        status, body = get(f"http://{addr}/api/sessions")
        if status != 200:
            return f"GET /api/sessions answered {status} {body[:80]!r}"
        kill_group(p, signal.SIGTERM)
        end = time.time() + 10
        while group_alive(p) and time.time() < end:
            time.sleep(0.2)
        if group_alive(p):
            return "still running 10 s after SIGTERM"
        return None
    finally:
        kill_group(p, signal.SIGKILL)
        p.wait()


def main(argv):
    listing, keep = "--list" in argv, "--keep" in argv
    args = [a for a in argv if not a.startswith("--")]
    readme = os.path.abspath(args[0] if args else os.path.join(ROOT, "README.md"))
    try:
        found = blocks(readme)
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    if listing:
        for line, kind, opt, cmds in found:
            how = f"skip: {opt}" if kind == "skip" else f"{kind} (timeout {opt} s)"
            print(f"README line {line}: {how}")
            for c in cmds:
                print(f"    {c}")
        return 0
    if subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True).stdout.strip():
        print("readme-check: this checkout has uncommitted changes; the clone has HEAD only (README read from here)")
    work = tempfile.mkdtemp(prefix="readme-check-")
    repo, env = clone(work)
    print(f"readme-check: clone in {repo}, its target/ linked to {os.path.join(ROOT, 'target')}", flush=True)
    failed, n = 0, 0
    for line, kind, opt, cmds in found:
        for cmd in cmds:
            if kind == "skip":
                print(f"SKIP  {cmd}  ({opt})", flush=True)
                continue
            n += 1
            log_path = os.path.join(work, f"cmd{n}.log")
            print(f"....  {kind}: {cmd}  (log {log_path})", flush=True)
            t0 = time.time()
            with open(log_path, "w") as log:
                why = (check_exits if kind == "exits" else check_serves)(cmd, opt, repo, env, log)
            took = f"{time.time() - t0:.0f} s"
            if why:
                failed += 1
                print(f"FAIL  {kind}: {cmd}  ({why}, {took}); last lines of {log_path}:", flush=True)
                with open(log_path, encoding="utf-8", errors="replace") as f:
                    print("".join("      " + l for l in f.readlines()[-15:]), end="")
            else:
                print(f"PASS  {kind}: {cmd}  ({took})", flush=True)
    print(f"readme-check: {n - failed} of {n} commands passed" + (f"; logs in {work}" if failed or keep else ""))
    if not failed and not keep:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
