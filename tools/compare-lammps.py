#!/usr/bin/env python3
"""raceway's DEM throughput against LAMMPS on the same work, measured side by side.

The work: N spheres of 6 mm and 1000 kg/m^3, started on a lattice with seeded random velocities in
a closed box under gravity, pour and settle for S steps of 1e-5 s. Both codes get the same state
and the same laws: a linear spring-dashpot with k_n = 1.6e4 N/m and restitution 0.9 (damping from
the reduced mass, m/2 between two spheres and m against a wall), a tangential spring of k_t = 2/7
k_n with the same damping ratio, and Coulomb friction 0.3, on every pair and every wall. The runs
alternate (LAMMPS, raceway, LAMMPS, ...), so that a drift of the machine's speed hits both. Each
code's own clock of its time loop is read: LAMMPS's "Loop time", raceway's `wall_seconds` of
`summary.json`, which leave out reading the input.

It prints particle-steps per second of every run, then the median of each and the ratio
raceway/LAMMPS of the medians; the last line is the ratio alone.

With `--packed`, both start instead from the lattice's bed poured and settled by raceway for
SETTLE steps (its last particle snapshot: positions, velocities and angular velocities; no
contact springs, in either code), so that the timed steps are those of a packed bed, where
every particle touches its neighbours, as in a raceway's bed.

Needs LAMMPS's `lmp` on the PATH (Debian and Ubuntu: `apt-get install lammps`) and a release build
(`cargo build --release`). With `--threads T`, raceway runs T threads and LAMMPS T MPI ranks
(`mpirun -np T`), or one rank when T is 1. The ranks split the box across x and y only
(`processors * * 1`): split in height, one rank would hold most of a settled bed.

With `--scaling`, it times instead each code on one core, two independent copies of it at once,
and one process on two cores (raceway on two threads, LAMMPS on two ranks), in turn: the second
says what this machine gives two unrelated processes, the bound for the third. Each copy's rate
is over its own run, so the one that ends last had the machine to itself for its last moments:
the two-copies figure leans high by up to the gap between their ends.

usage: tools/compare-lammps.py [--particles N] [--steps S] [--threads T] [--runs R]
                               [--packed] [--settle SETTLE] [--raceway PATH] [--keep DIR]
                               [--scaling]
"""

import argparse
import json
import math
import random
import re
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

DIAMETER = 0.006  # m
DENSITY = 1000.0  # kg/m^3
STIFFNESS = 1.6e4  # N/m
RESTITUTION = 0.9
FRICTION = 0.3
TANGENTIAL_RATIO = 2.0 / 7.0
DT = 1e-5  # s
GRAVITY = 9.81  # m/s^2
PITCH = 1.1 * DIAMETER  # lattice spacing of the start
SIDE = 20  # spheres along x and y
HEADROOM = 0.05  # m of box above the top layer


def bed(n_wanted, seed=20261223):
    """The lattice of the start with its velocities, and the box: ((x, v, w) triples, box size)."""
    layers = max(1, round(n_wanted / SIDE**2))
    rng = random.Random(seed)
    spheres = []
    for k in range(layers):
        for j in range(SIDE):
            for i in range(SIDE):
                x = tuple((c + 0.5) * PITCH for c in (i, j, k))
                v = tuple(rng.uniform(-0.5, 0.5) for _ in range(3))
                spheres.append((x, v, (0.0, 0.0, 0.0)))
    box = (SIDE * PITCH, SIDE * PITCH, layers * PITCH + HEADROOM)
    return spheres, box


def damping_rate(reduced_mass, stiffness):
    """LAMMPS's gamma (1/s) of a linear dashpot whose force is reduced_mass * gamma * v: the
    damping 2 zeta sqrt(M k) of restitution e, zeta = alpha/sqrt(1 + alpha^2), alpha = -ln(e)/pi,
    divided by M."""
    alpha = -math.log(RESTITUTION) / math.pi
    zeta = alpha / math.sqrt(1.0 + alpha * alpha)
    return 2.0 * zeta * math.sqrt(stiffness / reduced_mass)


def write_lammps(work, spheres, box, steps):
    mass = DENSITY * math.pi * DIAMETER**3 / 6.0
    kt = TANGENTIAL_RATIO * STIFFNESS
    pair = (STIFFNESS, kt, damping_rate(mass / 2, STIFFNESS), damping_rate(mass / 2, kt))
    wall = (STIFFNESS, kt, damping_rate(mass, STIFFNESS), damping_rate(mass, kt))
    lines = [f"raceway comparison bed", "", f"{len(spheres)} atoms", "1 atom types", ""]
    lines += [f"0 {box[a]:.9g} {lo}lo {lo}hi" for a, lo in enumerate("xyz")]
    lines += ["", "Atoms # sphere", ""]
    lines += [f"{i} 1 {DIAMETER} {DENSITY} {x[0]:.17g} {x[1]:.17g} {x[2]:.17g}"
              for i, (x, _, _) in enumerate(spheres, 1)]
    lines += ["", "Velocities", ""]
    lines += [f"{i} {v[0]:.17g} {v[1]:.17g} {v[2]:.17g} {w[0]:.17g} {w[1]:.17g} {w[2]:.17g}"
              for i, (_, v, w) in enumerate(spheres, 1)]
    (work / "bed.data").write_text("\n".join(lines) + "\n")
    law = lambda k: " ".join(f"{x:.9g}" for x in k) + f" {FRICTION} 1"
    walls = "\n".join(
        f"fix wall{a} all wall/gran hooke/history {law(wall)} {a}plane 0 {box[i]:.9g}"
        for i, a in enumerate("xyz"))
    (work / "in.bed").write_text(f"""units si
atom_style sphere
boundary f f f
processors * * 1
comm_modify vel yes
read_data bed.data
pair_style gran/hooke/history {law(pair)}
pair_coeff * *
neighbor {0.1 * DIAMETER} bin
neigh_modify delay 0 every 1 check yes
fix grav all gravity {GRAVITY} vector 0 0 -1
{walls}
fix step all nve/sphere
timestep {DT}
thermo {max(1, steps // 10)}
run {steps}
""")


def write_raceway(work, spheres, box, steps, name="bed.toml", snapshot=False):
    contact = (f"stiffness = {STIFFNESS}\nrestitution = {RESTITUTION}\nfriction = {FRICTION}\n"
               f"stiffness_ratio = {TANGENTIAL_RATIO!r}\n")
    inserts = "".join(
        f"\n[[particles.insert]]\nposition = [{x[0]!r}, {x[1]!r}, {x[2]!r}]\n"
        f"velocity = [{v[0]!r}, {v[1]!r}, {v[2]!r}]\n"
        f"angular_velocity = [{w[0]!r}, {w[1]!r}, {w[2]!r}]\n" for x, v, w in spheres)
    end = steps * DT
    shot = f"snapshot_interval = {end!r}\n" if snapshot else ""
    (work / name).write_text(f"""# The comparison bed of tools/compare-lammps.py.
[run]
end_time = {end!r}
dt = {DT}

[domain]
min = [0.0, 0.0, 0.0]
max = [{box[0]!r}, {box[1]!r}, {box[2]!r}]
gravity = [0.0, 0.0, -{GRAVITY}]

[particles]
diameter = {DIAMETER}
density = {DENSITY}
{inserts}
[contact.particle]
{contact}
[contact.wall]
{contact}
[output]
series_interval = {end / 4!r}
{shot}""")


def read_snapshot(path):
    """Centres, velocities and angular velocities of one of raceway's particle snapshots (VTK
    XML PolyData, raw appended data with UInt64 block headers), in file order."""
    raw = path.read_bytes()
    head, _, data = raw.partition(b'<AppendedData encoding="raw">')
    data = data[data.index(b"_") + 1:]
    arrays = {}
    for m in re.finditer(rb'Name="(\w+)" NumberOfComponents="3" format="appended" offset="(\d+)"', head):
        offset = int(m.group(2))
        (size,) = struct.unpack_from("<Q", data, offset)
        flat = struct.unpack_from(f"<{size // 8}d", data, offset + 8)
        arrays[m.group(1).decode()] = [flat[k:k + 3] for k in range(0, len(flat), 3)]
    return list(zip(arrays["Points"], arrays["velocity"], arrays["angular_velocity"]))


def settle(work, binary, spheres, box, steps):
    """The lattice poured and settled by raceway for `steps` steps: its last snapshot."""
    write_raceway(work, spheres, box, steps, name="settle.toml", snapshot=True)
    run = work / "settle"
    shutil.rmtree(run, ignore_errors=True)
    subprocess.run([binary, "run", "settle.toml", "--out", str(run), "--quiet"], cwd=work, check=True)
    last = sorted((run / "snapshots").glob("particles_*.vtp"))[-1]
    settled = read_snapshot(last)
    if len(settled) != len(spheres):
        sys.exit(f"the settled bed has {len(settled)} particles, not {len(spheres)} ({last})")
    return settled


def lammps_cmd(threads, tag):
    lmp = ["lmp", "-in", "in.bed", "-log", "none", "-screen", f"lammps{tag}.out"]
    return lmp if threads == 1 else ["mpirun", "--allow-run-as-root", "-np", str(threads)] + lmp


def lammps_result(work, n, steps, tag):
    out = (work / f"lammps{tag}.out").read_text()
    loop = re.search(r"Loop time of ([0-9.eE+-]+) on", out)
    if not loop:
        sys.exit(f"no 'Loop time' in LAMMPS's output ({work / f'lammps{tag}.out'})")
    return n * steps / float(loop.group(1))


def raceway_cmd(binary, threads, tag):
    return [binary, "run", "bed.toml", "--out", f"run{tag}", "--threads", str(threads), "--quiet"]


def raceway_result(work, n, tag):
    run = work / f"run{tag}"
    summary = json.loads((run / "summary.json").read_text())
    if summary["status"] != "completed" or summary["particles"] != n:
        sys.exit(f"raceway's run did not complete with its {n} particles ({run / 'summary.json'})")
    return n * summary["steps"] / summary["wall_seconds"]


def together(work, cmds):
    """Runs the commands at once in `work` and waits for all of them; a raceway run's output
    directory is emptied first."""
    for c in cmds:
        if "--out" in c:
            shutil.rmtree(work / c[c.index("--out") + 1], ignore_errors=True)
    procs = [subprocess.Popen(c, cwd=work, stdout=subprocess.DEVNULL) for c in cmds]
    for c, p in zip(cmds, procs):
        if p.wait() != 0:
            for q in procs:
                q.kill()
            sys.exit(f"{' '.join(map(str, c))} failed in {work}")


def lammps_rate(work, threads, n, steps):
    together(work, [lammps_cmd(threads, "")])
    return lammps_result(work, n, steps, "")


def raceway_rate(work, binary, threads, n, steps):
    together(work, [raceway_cmd(binary, threads, "")])
    return raceway_result(work, n, "")


def scaling(work, binary, n, steps, runs):
    """Each code alone on one core, two independent copies at once (what the machine gives two
    unrelated processes), and one process on two cores, in turn; prints each round and the
    medians of the speed-ups over one alone."""
    codes = {
        "LAMMPS": (lammps_cmd, lambda tag: lammps_result(work, n, steps, tag)),
        "raceway": (lambda t, tag: raceway_cmd(binary, t, tag),
                    lambda tag: raceway_result(work, n, tag)),
    }
    seen = {name: ([], [], []) for name in codes}
    for r in range(runs):
        for name, (cmd, rate) in codes.items():
            together(work, [cmd(1, "")])
            alone = rate("")
            together(work, [cmd(1, "-a"), cmd(1, "-b")])
            pair = rate("-a") + rate("-b")
            together(work, [cmd(2, "")])
            two = rate("")
            for k, x in enumerate((alone, pair / alone, two / alone)):
                seen[name][k].append(x)
            print(f"run {r + 1}, {name}: one core {alone:.3e} particle-steps/s; two copies at "
                  f"once {pair / alone:.3f} times that together; one process on two cores "
                  f"{two / alone:.3f} times", flush=True)
    for name, (alone, pair, two) in seen.items():
        print(f"median, {name}: one core {statistics.median(alone):.3e}; two copies "
              f"{statistics.median(pair):.3f}x; two cores {statistics.median(two):.3f}x")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--particles", type=int, default=20000)
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--packed", action="store_true",
                    help="time a packed bed: the lattice poured and settled first")
    ap.add_argument("--settle", type=int, default=30000, help="steps of the settling (--packed)")
    ap.add_argument("--raceway", default="target/release/raceway")
    ap.add_argument("--keep", help="write the inputs and outputs here instead of a temporary folder")
    ap.add_argument("--scaling", action="store_true",
                    help="instead: each code on one core, two copies at once, and on two cores")
    a = ap.parse_args()
    binary = Path(a.raceway).resolve()
    if not binary.exists():
        sys.exit(f"no raceway binary at {a.raceway}: run `cargo build --release` first")
    if not shutil.which("lmp"):
        sys.exit("no `lmp` on the PATH: install LAMMPS (e.g. `apt-get install lammps`)")
    if (a.threads > 1 or a.scaling) and not shutil.which("mpirun"):
        sys.exit("LAMMPS on more than one core needs `mpirun`")
    work = (Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="compare-lammps-"))).resolve()
    work.mkdir(parents=True, exist_ok=True)
    spheres, box = bed(a.particles)
    if a.packed:
        spheres = settle(work, binary, spheres, box, a.settle)
    n = len(spheres)
    write_lammps(work, spheres, box, a.steps)
    write_raceway(work, spheres, box, a.steps)
    what = "one core, two copies, two cores" if a.scaling else f"{a.threads} thread(s)"
    print(f"{n} spheres{' (packed)' if a.packed else ''}, {a.steps} steps of {DT} s, "
          f"{what}, {a.runs} run(s) each, in {work}")
    if a.scaling:
        scaling(work, str(binary), n, a.steps, a.runs)
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
        return
    lammps, ours = [], []
    for r in range(a.runs):
        lammps.append(lammps_rate(work, a.threads, n, a.steps))
        ours.append(raceway_rate(work, binary, a.threads, n, a.steps))
        print(f"run {r + 1}: LAMMPS {lammps[-1]:.3e}, raceway {ours[-1]:.3e} particle-steps/s "
              f"(ratio {ours[-1] / lammps[-1]:.3f})")
    ratio = statistics.median(ours) / statistics.median(lammps)
    print(f"median: LAMMPS {statistics.median(lammps):.3e}, raceway {statistics.median(ours):.3e} "
          f"particle-steps/s")
    print(f"raceway/LAMMPS = {ratio:.3f}")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
