"""Command-line interface: ``transpressor --help``."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import click
import numpy as np

from .cli_checks import (
    FINITE, IK_RATE, IMAGE_SUFFIXES, OneLineError, OneLineGroup, check_size, dumps, load_pose_file, output_dir,
    output_file,
)
from .cli_checks import WORKER_RSS_BYTES
from .outputs import save_npy, staged, write_text
from . import cell
from .poses import paper_pose, pose_from_xyz_rpy
from .robot import Transpressor
from .validation import index_pair, pose_batch


def robot_options(f):
    """``--a2 --d4 --a5 --d1`` (the paper's defaults), passed on as ``robot``."""

    @click.option("--a2", type=FINITE, default=3.0, show_default=True, help="Upper arm length a2 (> 0).")
    @click.option("--d4", type=FINITE, default=2.0, show_default=True, help="Forearm length d4 (> 0).")
    @click.option("--a5", type=FINITE, default=0.5, show_default=True, help="Wrist offset a5 (> 0).")
    @click.option("--d1", type=FINITE, default=0.0, show_default=True, help="Base height d1.")
    @functools.wraps(f)
    def wrapper(a2, d4, a5, d1, **kw):
        try:
            robot = Transpressor(a2=a2, d4=d4, a5=a5, d1=d1)
        except ValueError as exc:
            # Transpressor's messages start with the parameter at fault (a2 = ... is too large).
            # The envelope's start with the ratio at fault (a5/d4 = ...): both options named.
            names = str(exc).split()[0].replace("|", "").split("(")[0].split("/")
            hint = "/".join(f"--{n}" for n in names if n in ("a2", "d4", "a5", "d1")) or None
            raise click.BadParameter(str(exc), param_hint=hint) from exc
        return f(robot=robot, **kw)

    return wrapper


def cell_options(f):
    """``--urdf FILE [--tip LINK]``, ``--tool X Y Z R P Y``, ``--base X Y Z R P Y``: the robot in its cell.

    Goes below :func:`robot_options` (it rebuilds the ``robot`` that one made): ``--urdf`` replaces
    the design options by the file's, ``--tool`` is the TCP in the flange (or in ``--tip``'s frame),
    ``--base`` the robot's base (or the file's base link) in the world; poses are then TCP poses
    in the world.
    """

    @click.option("--urdf", "urdf_file", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
                  help="Your robot: a URDF of the Transpressor family (refused with the reason otherwise).")
    @click.option("--tip", "tip_link", default=None, metavar="LINK", help="With --urdf: the chain's end link (default: the leaf below 6 joints).")
    @click.option("--tool", type=FINITE, nargs=6, default=None, metavar="X Y Z R P Y", help="TCP in the flange frame (rpy in rad).")
    @click.option("--base", type=FINITE, nargs=6, default=None, metavar="X Y Z R P Y", help="Robot base in the world (rpy in rad).")
    @functools.wraps(f)
    def wrapper(robot, urdf_file, tip_link, tool, base, **kw):
        import dataclasses

        ctx = click.get_current_context()
        T_tool = None if tool is None else pose_from_xyz_rpy(tool[:3], tool[3:])
        T_base = None if base is None else pose_from_xyz_rpy(base[:3], base[3:])
        try:
            if urdf_file is not None:
                given = [n for n in ("a2", "d4", "a5", "d1") if ctx.get_parameter_source(n) != click.core.ParameterSource.DEFAULT]
                if given:
                    raise click.UsageError(f"--urdf gives the design; drop --{', --'.join(given)}")
                robot = Transpressor.from_urdf(urdf_file, tip_link=tip_link, tool=T_tool, base=T_base)
            elif tip_link is not None:
                raise click.UsageError("--tip goes with --urdf")
            elif T_tool is not None or T_base is not None:
                robot = dataclasses.replace(robot, tool=T_tool, base=T_base)
        except ValueError as exc:
            hint = "--urdf" if urdf_file else "--tool" if str(exc).startswith("tool") else "--base" if str(exc).startswith("base") else "--tool/--base"
            raise click.BadParameter(str(exc), param_hint=hint) from exc
        return f(robot=robot, **kw)

    return wrapper


def pose_options(f):
    """The ways to give target poses; passed on as ``poses`` (``(N, 4, 4)``)."""

    @click.option("--xyz", type=FINITE, nargs=3, default=None, help="Target position X Y Z.")
    @click.option("--rpy", type=FINITE, nargs=3, default=None, help="Roll pitch yaw (rad), R = Rz(y) Ry(p) Rx(r).")
    @click.option("--matrix", type=FINITE, nargs=16, default=None, help="16 numbers, the 4x4 pose row by row.")
    @click.option(
        "--file",
        "pose_file",
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        default=None,
        help="Poses from a .npy file ((N,4,4) or (N,16)) or a text file with 16 numbers per line.",
    )
    @click.option(
        "--paper-pose",
        "paper_pez",
        type=FINITE,
        default=None,
        help="The paper's pose (Eq. 1: on the z1 axis, x_E = -z1, z_E = x1) at height p_Ez (the default when no pose is given: sqrt(5)).",
    )
    @functools.wraps(f)
    def wrapper(xyz, rpy, matrix, pose_file, paper_pez, **kw):
        given = [x is not None for x in (xyz, matrix, pose_file, paper_pez)]
        if sum(given) > 1:
            raise click.UsageError("give only one of --xyz, --matrix, --file, --paper-pose")
        if rpy is not None and xyz is None:
            raise click.UsageError("--rpy goes with --xyz")
        if xyz is not None:
            raw, name = pose_from_xyz_rpy(xyz, rpy or (0.0, 0.0, 0.0)), "--xyz/--rpy"
        elif matrix is not None:
            raw, name = np.array(matrix, dtype=float).reshape(4, 4), "--matrix"
        elif pose_file is not None:
            raw, name = load_pose_file(pose_file, "--file"), f"--file {pose_file}: pose"
        else:
            raw, name = paper_pose(math.sqrt(5.0) if paper_pez is None else paper_pez), "--paper-pose"
        try:
            poses = pose_batch(raw, name)[0]
        except ValueError as exc:
            raise OneLineError(str(exc), exit_code=2) from exc
        return f(poses=poses, **kw)

    return wrapper


def _store_path(ctx: click.Context, param: click.Parameter, value: str | None) -> Path | None:
    """``--store``: an empty value is refused (as a Path it would be the current directory)."""
    if value is None or ctx.resilient_parsing:
        return value
    if not value.strip():
        raise click.BadParameter("is empty; give the directory for the chunk store", ctx=ctx, param=param)
    return Path(value)


def engine_options(f):
    """``--workers N`` / ``--scheduler ADDR`` and the chunk store; passed on as ``engine``, ``store``."""

    @click.option("--workers", type=click.IntRange(min=1), default=None, help="Run on a new dask LocalCluster with N worker processes (all on 127.0.0.1).")
    @click.option(
        "--scheduler", default=None, metavar="tcp://HOST:PORT",
        help="Run on an existing dask.distributed cluster. Warning: runs code from that cluster in this process "
        "(results are unpickled); use only clusters you trust.",
    )
    @click.option(
        "--connect-timeout", type=click.FloatRange(min=0, min_open=True), default=10.0, show_default=True, metavar="SECONDS",
        help="Give up on an unreachable --scheduler after this long.",
    )
    @click.option(
        "--store", type=click.Path(file_okay=False), default=None, callback=_store_path,
        help="Directory for finished chunks (default: OUTPUT's name + '.chunks'); a rerun resumes from it. "
        "One run at a time: a second run on a store in use is refused.",
    )
    @click.option("--fresh", is_flag=True, help="Discard chunks of an earlier run instead of resuming.")
    @click.option("--keep-chunks", is_flag=True, help="Keep the chunk store after success (default: remove it).")
    @functools.wraps(f)
    def wrapper(workers, scheduler, connect_timeout, store, fresh, keep_chunks, output, **kw):
        from .chunked import Engine, RunError, StoreError, remove_store

        try:
            engine = Engine(workers=workers, scheduler=scheduler, connect_timeout=connect_timeout)
        except ValueError as exc:
            raise click.UsageError(str(exc)) from exc
        store = store or output.with_name(output.stem + ".chunks")
        try:
            if fresh:
                remove_store(store)
            output.parent.mkdir(parents=True, exist_ok=True)
            click.echo(f"engine: {engine.describe()}; chunks in {store}", err=True)
            f(engine=engine, store=store, output=output, **kw)
        except (ValueError, RunError) as exc:  # bad ranges, another job's store, store in use, bad chunk, no cluster
            raise click.ClickException(str(exc)) from exc
        except KeyboardInterrupt:
            raise click.ClickException(f"interrupted; finished chunks are kept in {store}, rerun the same command to resume")
        if not keep_chunks:
            try:
                remove_store(store)
            except StoreError as exc:  # another run took it over since ours released it, or it is read-only
                click.echo(f"warning: {exc}; not removing it", err=True)

    return wrapper


def _serve_until_interrupted(url: str, host: str) -> None:
    """Keep this process (and its meshcat server) alive until Ctrl-C, SIGTERM or SIGHUP.

    Call it inside :func:`viz.server.ending_with_signals`, which turns SIGTERM/SIGHUP
    into ``SystemExit`` and stops the server on the way out.
    """
    import time

    from viz.server import exposure_warning

    warning = exposure_warning(host)
    if warning:
        click.echo(warning, err=True)
    click.echo(f"live meshcat viewer at {url}  (Ctrl-C to stop)")
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass


def checked_first(check):
    """Run ``check(yes=..., **params)`` before the command (and its engine) starts; consumes ``--yes``."""

    def deco(f):
        @functools.wraps(f)
        def wrapper(**kw):
            check(yes=kw.pop("yes", False), **kw)
            return f(**kw)

        return wrapper

    return deco


def yes_option(f):
    return click.option("--yes", is_flag=True, help="Run even when the estimated time or memory is large.")(f)


@click.group(cls=OneLineGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="transpressor")
@click.option("--debug", is_flag=True, help="Show Python tracebacks instead of one-line errors (or set TRANSPRESSOR_DEBUG=1).")
def main(debug: bool) -> None:
    """Kinematics of the cuspidal 6R Transpressor robot (Feess & Weiss): all IK solutions,
    singularities and the URDF model. Angles are DH angles in radians.

    Every error is one line, "Error: ...", naming the option or file at fault; large jobs
    are refused with their estimated time and memory unless --yes is given.
    """


@main.command("warm")
@click.option("--force", is_flag=True, help="Run every kernel again even if the cache is marked warm (then they load).")
def warm_cmd(force: bool) -> None:
    """Compile every numba kernel into the on-disk cache now, so that the first IK call of
    each later process loads it (under a second) instead of compiling (about 30 s).

    Once per version of the kernels' sources; ./run does it at set-up. The cache is
    NUMBA_CACHE_DIR or ~/.cache/transpressor. Progress goes to stderr, one line per step.
    """
    from . import _jit
    from .warm import warm

    def progress(line: str) -> None:
        click.echo(f"warm: {line}", err=True)

    report = warm(progress, force=force)
    if report["skipped"]:
        click.echo(f"warm: kernels already compiled in {_jit.CACHE_DIR} (--force to run them again)", err=True)
    else:
        click.echo(
            f"warm: {report['compiled']} kernels compiled, {report['loaded']} loaded, in {report['seconds']:.0f} s; cache {_jit.CACHE_DIR}",
            err=True,
        )


@main.command()
@robot_options
def info(robot: Transpressor) -> None:
    """Print the DH table, the home pose and det J there."""
    q0 = np.zeros(6)
    click.echo(f"Transpressor a2={robot.a2:g} d4={robot.d4:g} a5={robot.a5:g} d1={robot.d1:g}")
    click.echo("DH table (T_{i+1} = T_i Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)):")
    click.echo(robot.describe())
    click.echo("FK of the home pose q = 0:")
    # Rounded, and + 0.0 turns -0.0 into 0.0: rounding noise such as -6e-17 would print as "-0.".
    click.echo(np.array2string(np.round(robot.fk(q0), 12) + 0.0, precision=6, suppress_small=True))
    det, det_pin = (float(np.round(x, 12)) + 0.0 for x in (robot.det_jacobian(q0), np.linalg.det(robot.jacobian(q0))))
    click.echo(f"det J(q=0) = {det:.6g}  (Pinocchio: {det_pin:.6g})")


@main.command()
@robot_options
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=output_file(),
    help="Write here (default: stdout).",
)
def urdf(robot: Transpressor, output: Path | None) -> None:
    """Generate the URDF of the robot."""
    text = robot.urdf()
    if output is None:
        click.echo(text, nl=False)
    else:
        write_text(output, text)
        click.echo(f"wrote {output}", err=True)


@main.command()
@robot_options
@cell_options
@pose_options
@click.option(
    "--method",
    type=click.Choice(["auto", "exact", "analytic", "sampling"]),
    default="auto",
    show_default=True,
    help="auto: closed form for the paper's pose families, exact root finding otherwise.",
)
@click.option("--n", "n_samples", type=click.IntRange(min=3), default=50, show_default=True, help="Circle samples for --method sampling (>= 3).")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table (NaN / infinity as null).")
@yes_option
def ik(robot: Transpressor, poses: np.ndarray, method: str, n_samples: int, as_json: bool, yes: bool) -> None:
    """All inverse-kinematics solutions of the target pose(s)."""
    # Sampling: per pose n samples on 4 branches (the README's 5,280 poses/s at n = 50).
    per_pose = n_samples / 50 / 5280 if method == "sampling" else 1 / IK_RATE
    check_size(f"ik of {len(poses)} pose(s)", len(poses) * per_pose, len(poses) * 4000 + 9.0 * n_samples, yes, "--n or the poses")
    results = robot.ik_batch(poses, method=method, n=n_samples)  # errors: one line, from the root group
    if as_json:  # one shape for one pose and for many: {"robot", "poses": [one record per pose]}
        data = [with_q_dh(robot, r.to_dict(robot.det_jacobian(r.q) if r.count else None)) for r in results]
        click.echo(dumps({"robot": robot.record(), "poses": data}, indent=2))
        return
    for k, res in enumerate(results):
        if len(results) > 1:
            click.echo(f"pose {k}:")
        click.echo(res.table(robot.det_jacobian(res.q) if res.count else None, convention=cell.convention(robot)))


def with_q_dh(robot: Transpressor, record: dict) -> dict:
    """A pose record of ``ik --json`` with each solution's DH angles ``"q_dh"`` beside its joint values ``"q"``."""
    for sol in record["solutions"]:
        sol["q_dh"] = [float(v) for v in robot.to_dh(np.array(sol["q"]))]
    return record


def _given_pose_option() -> str:
    """The option the target pose came from (for messages)."""
    params = click.get_current_context().params
    for key, opt in (("xyz", "--xyz"), ("matrix", "--matrix"), ("pose_file", "--file"), ("paper_pez", "--paper-pose")):
        if params.get(key) is not None:
            return opt
    return "--paper-pose"


VIEW_MAX_DISTANCE = 1e3  # in arm sizes: meshcat draws in float32, and a farther target is a dot in an empty scene


def _check_drawable(robot: Transpressor, T: np.ndarray) -> None:
    """Refuse a target the viewer cannot draw (its coordinates overflow float32 or dwarf the arm)."""
    size = robot.a2 + robot.d4 + robot.a5 + abs(robot.d1)
    bound = VIEW_MAX_DISTANCE * size + (0.0 if robot.base is None else float(np.abs(robot.base[:3, 3]).max()))
    dist = float(np.abs(T[:3, 3]).max())  # max-norm: no overflow of a sum of squares
    if dist > bound:
        raise click.BadParameter(f"the target is {dist:g} from the origin, more than {VIEW_MAX_DISTANCE:g} arm sizes "
                                 f"({bound:g}): nothing to show", param_hint=_given_pose_option())


@main.command()
@robot_options
@cell_options
@pose_options
@click.option("--layout", type=click.Choice(["overlay", "grid"]), default="overlay", show_default=True)
@click.option("--path", "path_ij", type=click.IntRange(min=0), nargs=2, default=None, help="Animate the certified path between solutions I J.")
@click.option("--index", "pose_index", type=click.IntRange(min=0), default=0, show_default=True, help="Which pose of a --file with several.")
@click.option(
    "--html", "html", type=click.Path(dir_okay=False, path_type=Path), default=None,
    callback=output_file((".html", ".htm")), help="Write a self-contained offline HTML.",
)
@click.option("--no-server", is_flag=True, help="Do not keep serving: write --html and exit.")
@click.option("--host", default=None, help="Interface the live viewer listens on (default 127.0.0.1: this machine only).")
def view(
    robot: Transpressor, poses: np.ndarray, layout: str, path_ij, pose_index: int, html: Path | None, no_server: bool, host: str | None
) -> None:
    """Show every IKS of the pose in a browser (meshcat), optionally animate a change of solution."""
    from viz.record import start_viewer
    from viz.scene import show_solutions
    from viz.server import LOOPBACK, ending_with_signals

    if no_server and html is None:
        raise click.UsageError("--no-server needs --html FILE")
    if no_server and host is not None:
        raise click.UsageError("--host applies to the live viewer only; drop it or --no-server")
    host = host or LOOPBACK
    if pose_index >= len(poses):
        raise click.BadParameter(f"{pose_index} is out of range: there are {len(poses)} pose(s), 0..{len(poses) - 1}", param_hint="--index")
    T = poses[pose_index]
    _check_drawable(robot, T)
    if len(poses) > 1:
        click.echo(f"showing pose {pose_index} of {len(poses)} (0..{len(poses) - 1}; --index K shows another)")
    if path_ij:  # checked before a meshcat server starts
        try:
            index_pair(path_ij, robot.ik(T).count, "--path")
        except ValueError as exc:
            raise OneLineError(str(exc), exit_code=2) from exc
    # A meshcat server only when it stays up (the page is written from the recorded scene);
    # it is stopped on every way out, and its URL is printed only then.
    with ending_with_signals():
        try:
            vis = None if no_server else start_viewer(host)
        except (RuntimeError, ValueError) as exc:
            raise click.ClickException(str(exc)) from exc
        try:
            v = show_solutions(robot, T, layout=layout, viewer=vis, path=tuple(path_ij) if path_ij else None)
        except ValueError as exc:
            raise click.ClickException(str(exc)) from exc
        for m in v.messages:
            click.echo(m)
        if path_ij and v.meta["path"] is None:  # no certified path: say so, never a page that looks like one
            raise click.ClickException(v.messages[-1])
        for node in v.nodes:
            click.echo(f"  {node}")
        if html is not None:
            write_text(html, v.page())
            click.echo(f"offline viewer written to {html}")
        if not no_server:
            _serve_until_interrupted(v.viewer.url(), host)


@main.command()
@robot_options
@cell_options
@click.option("--port", type=click.IntRange(0, 65535), default=8765, show_default=True, help="Port of the page (0: any free port).")
@click.option("--no-browser", is_flag=True, help="Do not open a browser; just print the URL.")
@click.option("--host", default=None, help="Interface to listen on (default 127.0.0.1: this machine only).")
@click.option("--allow-host", "allow_hosts", multiple=True, metavar="NAME[:PORT]",
              help="Also answer requests whose Host header is NAME (at the port, or at PORT); repeatable. "
                   "127.0.0.1, localhost and [::1] are always allowed.")
def explore(robot: Transpressor, port: int, no_browser: bool, host: str | None, allow_hosts: tuple[str, ...]) -> None:
    """Explore all IKS and certified paths live in the browser (a local server on 127.0.0.1).

    The design options, --urdf, --tool and --base set the robot the page starts from (its
    tool, base and limits are kept when the page changes the lengths). Pose and design inputs, the solutions table, the aspect classes and the pair matrix
    around meshcat's 3D view; see the README's Viewer section. The printed URL carries a
    token (a new secret each start): requests without it, or with another Host or Origin
    than this machine's, are refused.
    """
    import time
    import webbrowser

    from viz.explore import ExplorerServer, allowed_hosts
    from viz.server import LOOPBACK, exposure_warning

    host = host or LOOPBACK
    try:
        allowed_hosts(port, host, allow_hosts)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--allow-host") from None
    try:
        server = ExplorerServer(host, port, cell=None if robot == Transpressor() else robot, allow_hosts=allow_hosts)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from exc
    if exposure_warning(host):
        click.echo(f"warning: the explorer listens on {host}: it is reachable from other machines (anyone who sees "
                   "its token, sent in clear over HTTP, can use it; other names than localhost need --allow-host)", err=True)
    click.echo(f"explorer at {server.url}  (Ctrl-C to stop)", err=False)
    if not no_browser:
        webbrowser.open(server.url, new=2)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.close()


@main.command(short_help="Plot the count laws of a closed-form family (paper Sect. 3.3-3.4).")
@robot_options
@click.option("--family", type=click.Choice(["zaxis", "vertical"]), required=True, help="Which closed-form family.")
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=Path("counts.png"), show_default=True,
    callback=output_file(IMAGE_SUFFIXES), help="Plot (.png, .svg or .pdf).",
)
@click.option("--resolution", type=click.IntRange(min=2), default=400, show_default=True, help="Grid size of the plot.")
@yes_option
def counts(robot: Transpressor, family: str, output: Path, resolution: int, yes: bool) -> None:
    """Plot the count laws of a closed-form family (paper Sect. 3.3-3.4)."""
    from .counts import plot_counts, zaxis_borders

    # Closed-form counts, measured 1.3 us (z1 axis) and 4.7 us (vertical) each; the vertical
    # grid is a Python list of lists (about 40 bytes per entry) before it becomes an array.
    cells = 20 * resolution if family == "zaxis" else 2 * resolution * resolution
    check_size(f"counts --resolution {resolution}", cells * (1.3e-6 if family == "zaxis" else 4.7e-6), cells * 60.0, yes, "--resolution")

    output.parent.mkdir(parents=True, exist_ok=True)
    plot_counts(robot, family, output, resolution)
    if family == "zaxis":
        click.echo("count changes at p_Ez = " + ", ".join(f"{b:.4f}" for b in zaxis_borders(robot)))
    click.echo(f"wrote {output}")


def _map_orientation(rpy, family) -> tuple[np.ndarray, str]:
    if family is not None and rpy is not None:
        raise click.UsageError("give --rpy or --family, not both")
    if family == "vertical":
        return np.eye(3), "vertical z_E (Sect. 3.3 family)"
    if family == "horizontal":
        # The orientation of the paper's pose (Eq. 1): x_E = -z1, z_E = x1 (Sect. 3.4 on the z1 axis).
        return paper_pose()[:3, :3], "orientation of the paper's pose (Eq. 1): z_E = x1, x_E = -z1"
    rpy = rpy if rpy is not None else (0.3, 0.5, 0.7)
    return pose_from_xyz_rpy((0, 0, 0), rpy)[:3, :3], f"fixed orientation rpy = ({rpy[0]:g}, {rpy[1]:g}, {rpy[2]:g})"


def _check_map(robot, at_xyz, rpy, family, extent, resolution, workers, yes, **_) -> None:
    if at_xyz is not None and (rpy is not None or family is not None or extent is not None):
        raise click.UsageError("--at (an orientation slice) takes no --rpy, --family or --extent")
    if family is not None and rpy is not None:
        raise click.UsageError("give --rpy or --family, not both")
    if extent is not None and not (extent[0] < extent[1] and extent[2] < extent[3]):
        raise click.BadParameter(f"need U_LO < U_HI and V_LO < V_HI, got {' '.join(f'{x:g}' for x in extent)}", param_hint="--extent")
    if extent is not None and not all(math.isfinite(hi - lo) for lo, hi in (extent[:2], extent[2:])):
        # the grid's spacing (hi - lo) / (n - 1) would overflow to inf and the poses to NaN
        raise click.BadParameter(f"the window {' '.join(f'{x:g}' for x in extent)} is wider than the largest float", param_hint="--extent")
    n_u, n_v = (2 * resolution + 1, resolution) if at_xyz is not None else (resolution, resolution)
    # Per pose: its count and flag, their concatenation, the RGB float image and the plot's
    # copies, and for vertical z_E the closed-form law over all poses (about 200 bytes); plus
    # one chunk (>= 4096 poses) of solver output (~2.1 kB per pose) in-process, or per --workers
    # worker its measured resident set (WORKER_RSS_BYTES, with a 4096-pose chunk) and any larger chunk.
    chunk = 2100.0 * max(4096, n_u)
    nbytes = 200.0 * n_u * n_v + (workers * (WORKER_RSS_BYTES + chunk - 2100.0 * 4096) if workers else chunk)
    check_size(f"map of {n_u}x{n_v} = {n_u * n_v:,} poses", n_u * n_v / IK_RATE, nbytes, yes, "--resolution")


@main.command("map")
@robot_options
@cell_options
@click.option("--plane", type=click.Choice(["xz", "yz", "xy"]), default="xz", show_default=True, help="Workspace slice plane.")
@click.option("--offset", type=FINITE, default=0.0, show_default=True, help="Position of the plane along its normal axis.")
@click.option("--rpy", type=FINITE, nargs=3, default=None, help="Fixed orientation (rad), R = Rz(y) Ry(p) Rx(r) [default 0.3 0.5 0.7].")
@click.option(
    "--family", type=click.Choice(["vertical", "horizontal"]), default=None,
    help="Fixed orientation of a paper family: vertical z_E (Sect. 3.3) or that of the paper's pose, Eq. 1 (Sect. 3.4).",
)
@click.option("--at", "at_xyz", type=FINITE, nargs=3, default=None, help="Orientation slice instead: fixed position X Y Z, z_E over the sphere.")
@click.option("--resolution", type=click.IntRange(min=2), default=400, show_default=True, help="Grid points per side (orientation: polar rows; azimuth gets twice as many).")
@click.option("--extent", type=FINITE, nargs=4, default=None, help="Workspace window U_LO U_HI V_LO V_HI [default: the reach].")
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=Path("out/map.png"), show_default=True,
    callback=output_file(IMAGE_SUFFIXES, siblings=(".npz",)), help="Plot (.png, .svg or .pdf); the counts go next to it as .npz.",
)
@yes_option
@checked_first(_check_map)
@engine_options
def count_map_cmd(robot: Transpressor, plane, offset, rpy, family, at_xyz, resolution, extent, output: Path, engine, store) -> None:
    """Map the number of IKS over a workspace slice or over z_E directions (exact solver, on Dask)."""
    from .maps import count_map, orientation_spec, plot_map, workspace_spec

    if at_xyz is not None:
        if rpy is not None or family is not None or extent is not None:
            raise click.UsageError("--at (an orientation slice) takes no --rpy, --family or --extent")
        spec = orientation_spec(robot, at_xyz, resolution)
    else:
        R, label = _map_orientation(rpy, family)
        spec = workspace_spec(robot, R, plane, offset, resolution, tuple(extent) if extent else None, label)
    cmap = count_map(spec, engine=engine, store=store)
    npz = output.with_suffix(".npz")
    with staged(npz, output) as (tmp_npz, tmp_plot):  # both files, or neither, replaced
        cmap.save(tmp_npz)
        plot_map(cmap, tmp_plot)
    hist = cmap.histogram()
    click.echo(f"{cmap.count.size} poses: " + ", ".join(f"{k} IKS: {v}" for k, v in hist.items())
               + (f"; continua: {int(cmap.infinite.sum())}" if cmap.infinite.any() else ""))
    click.echo(f"wrote {output} and {npz}")


def _check_sweep(grid_n, a2_range, a5_range, poses, workers, yes, **_) -> None:
    from .envelope import envelope_violation

    for opt, (lo, hi) in (("--a2-range", a2_range), ("--a5-range", a5_range)):
        if not 0 < lo < hi:  # FROM = TO is no range: its heat map has no width
            raise click.BadParameter(f"need 0 < FROM < TO, got {lo:g} {hi:g}", param_hint=opt)
    for a2 in a2_range:  # d4 = 1; the envelope's ratio bounds are a box in a2/d4, a5/d4, a5/a2
        for a5 in a5_range:
            why = envelope_violation(a2, 1.0, a5)
            if why is not None:
                raise click.BadParameter(f"the design a2/d4 = {a2:g}, a5/d4 = {a5:g}: {why}", param_hint="--a2-range/--a5-range")
    designs = grid_n * grid_n
    # Per design: poses solves plus one path certification (~0.2 ms). Memory per chunk: the
    # pose sample, its scaled copy and the solver's (poses, 32, 6) output, ~2.3 kB per pose;
    # with --workers, each worker's measured resident set (WORKER_RSS_BYTES) on top.
    seconds = designs * (poses / IK_RATE + 2e-4)
    nbytes = 2300.0 * poses * (workers or 1) + (workers or 0) * WORKER_RSS_BYTES + 100.0 * designs
    check_size(f"sweep of {designs:,} designs x {poses:,} poses = {designs * poses:,} IK solves", seconds, nbytes, yes, "--grid or --poses")


@main.command(short_help="Sweep designs (a2/d4, a5/d4) with d4 = 1: largest IKS count, share of 16, Sect. 4 path certified.")
@click.option("--grid", "grid_n", type=click.IntRange(min=1), default=20, show_default=True, help="Designs per axis.")
@click.option("--a2-range", type=FINITE, nargs=2, default=(1.05, 4.0), show_default=True, help="a2/d4 from, to.")
@click.option("--a5-range", type=FINITE, nargs=2, default=(0.02, 1.5), show_default=True, help="a5/d4 from, to.")
@click.option("--poses", type=click.IntRange(min=1), default=2000, show_default=True, help="Sample poses per design (the same unit-scale sample for all).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=Path("out/sweep.png"), show_default=True,
    callback=output_file(IMAGE_SUFFIXES, siblings=(".npz",)), help="Heat maps (.png, .svg or .pdf); data next to it as .npz.",
)
@yes_option
@checked_first(_check_sweep)
@engine_options
def sweep(grid_n, a2_range, a5_range, poses, seed, output: Path, engine, store) -> None:
    """Sweep designs (a2/d4, a5/d4) with d4 = 1: largest IKS count, share of 16, Sect. 4 path certified."""
    from .sweep import SweepSpec, design_sweep, plot_sweep

    spec = SweepSpec((a2_range[0], a2_range[1], grid_n), (a5_range[0], a5_range[1], grid_n), poses, seed)
    res = design_sweep(spec, engine=engine, store=store)
    npz = output.with_suffix(".npz")
    with staged(npz, output) as (tmp_npz, tmp_plot):  # both files, or neither, replaced
        res.save(tmp_npz)
        plot_sweep(res, tmp_plot)
    mx = res.max_count
    click.echo(
        f"{mx.size} designs x {poses} poses: largest count 16 in {np.mean(mx == 16):.1%} of designs, "
        f"max over all {int(mx.max())}; linear path certified in {res.certified.mean():.1%} "
        f"(right-angle pose exists in {res.right_angle.mean():.1%})"
    )
    click.echo(f"wrote {output} and {npz}")


@main.command(short_help="Paper Sect. 4: aspect classes of the IKS and certified changes of solution between them.")
@robot_options
@cell_options
@pose_options
@click.option("--index", type=click.IntRange(min=0), default=0, show_default=True, help="Which pose of a --file with several (0-based).")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON (the schema of transpressor.cusp.cusp_report).")
@click.option(
    "--plot", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=output_file(IMAGE_SUFFIXES),
    help="Plot (.png, .svg or .pdf) of det J and its factors along the certified paths.",
)
def cusp(robot: Transpressor, poses: np.ndarray, index: int, as_json: bool, plot: Path | None) -> None:
    """Cuspidality at one pose (paper Sect. 4): the IKS by aspect class, a certified
    singularity-free path for every same-class pair, impossibility for the others.
    Default pose: the paper's pose (Eq. 1) at p_Ez = sqrt(5)."""
    from .cusp import cusp_report, format_report, plot_paths

    if index >= len(poses):
        raise click.BadParameter(f"{index} is out of range: {len(poses)} pose(s) given", param_hint="--index")
    if len(poses) > 1:
        # on stderr with --json, so that stdout stays one JSON document
        click.echo(f"pose {index} of {len(poses)} (0-based, --index {index}):", err=as_json)
    try:
        rep = cusp_report(robot, poses[index], progress=not as_json)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from exc
    if as_json:
        click.echo(dumps(rep, indent=1))
    else:
        click.echo(format_report(rep))
    if plot is not None:
        plot.parent.mkdir(parents=True, exist_ok=True)
        plot_paths(robot, rep, plot)
        click.echo(f"wrote {plot}", err=True)


@main.command(short_help="Sect. 4 proof conditions (the paper's and corrected) vs the certified linear path.")
@robot_options
@click.option("--grid", "grid_n", type=click.IntRange(min=2), default=40, show_default=True, help="Grid size over (a2/d4, a5/d4).")
@click.option(
    "--plot", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=output_file(IMAGE_SUFFIXES),
    help="Plot of the three regions (.png, .svg or .pdf).",
)
@yes_option
def conditions(robot: Transpressor, grid_n: int, plot: Path | None, yes: bool) -> None:
    """Sect. 4 proof conditions (paper's and corrected) vs the certified linear path."""
    from .conditions import check, grid, plot_grid

    # One path certification per design, measured about 0.2 ms.
    check_size(f"conditions on {grid_n}x{grid_n} designs", grid_n * grid_n * 2e-4, grid_n * grid_n * 100.0, yes, "--grid")

    rep = check(robot)
    click.echo(
        f"a2={robot.a2:g} d4={robot.d4:g} a5={robot.a5:g}: paper's conditions {rep.paper}, corrected {rep.corrected} "
        f"(margin {rep.corrected_margin:.4g}), linear path certified {rep.certified}"
    )
    a2s, a5s = np.linspace(1.05, 4.0, grid_n), np.linspace(0.02, 1.5, grid_n)
    v = grid(a2s, a5s)
    click.echo(
        f"grid {grid_n}x{grid_n} (d4 = 1): paper {v['paper'].mean():.1%}, corrected {v['corrected'].mean():.1%}, "
        f"certified {v['certified'].mean():.1%}; corrected but not certified: {int((v['corrected'] & ~v['certified']).sum())}"
    )
    if plot is not None:
        plot.parent.mkdir(parents=True, exist_ok=True)
        plot_grid(a2s, a5s, v, plot)
        click.echo(f"wrote {plot}", err=True)


@main.command("compare-ur5")
@click.option("--poses", "n_poses", type=click.IntRange(min=1), default=3, show_default=True, help="Random reachable UR5 poses.")
@click.option("--starts", type=click.IntRange(min=1), default=400, show_default=True, help="Multi-start Newton starts per UR5 pose.")
@yes_option
def compare_ur5(n_poses: int, starts: int, yes: bool) -> None:
    """Side by side: the Transpressor's certified changes of solution vs the (non-cuspidal) UR5."""
    from .cusp import cusp_report
    from .ur5 import compare, ur5_test_poses

    # One Newton run of up to 80 steps per start, measured about 1 ms (the path searches come on top).
    check_size(f"compare-ur5 with {n_poses} x {starts} Newton starts", n_poses * starts * 1e-3, 1e6 + n_poses * starts * 100.0, yes, "--poses or --starts")

    rep = cusp_report(Transpressor())
    sols = rep["solutions"]
    same = [p for p in rep["pairs"] if p["kind"] == "same_class"]
    n_ok = sum(p["status"] == "certified" for p in same)
    click.echo("robot                    pose   IKS  same-class/sign pairs  joined without singularity")
    click.echo(f"Transpressor (paper)     Sect.4 {len(sols):4d}  {len(same):21d}  {n_ok:4d} (certified)")
    for row in compare(ur5_test_poses(n_poses), starts=starts):
        click.echo(
            f"UR5 (example-robot-data) {row['pose']:5d} {row['iks']:4d}  {row['same_sign_pairs']:21d}  {row['joined']:4d} (search, sampled check)"
        )


@main.command()
@robot_options
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("out"), show_default=True, callback=output_dir)
@click.option("--serve", is_flag=True, help="Also serve the viewer live until Ctrl-C.")
@click.option("--host", default=None, help="With --serve: interface the live viewer listens on (default 127.0.0.1: this machine only).")
def demo(robot: Transpressor, out_dir: Path, serve: bool, host: str | None) -> None:
    """The main job on the given robot (default: the paper's a2=3, d4=2, a5=1/2)."""
    if host is not None and not serve:
        raise click.UsageError("--host applies to the live viewer only: add --serve")
    ctx = click.get_current_context()
    ctx.invoke(info, a2=robot.a2, d4=robot.d4, a5=robot.a5, d1=robot.d1)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "transpressor.urdf"
    write_text(path, robot.urdf())
    click.echo(f"URDF written to {path}")
    T = paper_pose()
    click.echo("\nThe paper's pose (Eq. 1) with p_Ez = sqrt(5):")
    click.echo(np.array2string(T, precision=6, suppress_small=True))
    click.echo(robot.ik(T).table())
    from .cusp import cusp_report, format_report

    click.echo("\nSect. 4, singularity-free changes of solution:")
    click.echo(format_report(cusp_report(robot, progress=True)))
    from viz.record import start_viewer
    from viz.scene import show_solutions
    from viz.server import LOOPBACK, ending_with_signals

    host = host or LOOPBACK
    with ending_with_signals():  # the meshcat server (--serve) ends with this command, however it ends
        try:
            vis = start_viewer(host) if serve else None
        except (RuntimeError, ValueError) as exc:
            raise click.ClickException(str(exc)) from exc
        v = show_solutions(robot, T, layout="grid", viewer=vis)
        html = out_dir / "viewer.html"
        write_text(html, v.page())
        click.echo(f"\noffline 3D viewer of the {len(v.q)} solutions: {html.resolve()} (open it in any browser)")
        if serve:
            _serve_until_interrupted(v.viewer.url(), host)


def tool_path_options(f):
    """``--start X Y Z R P Y --end X Y Z R P Y [--arc X Y Z R P Y] | --file F``; passed on as ``path``."""

    @click.option("--start", "start_pose", type=FINITE, nargs=6, default=None, metavar="X Y Z R P Y", help="Start pose: position and roll pitch yaw (rad), R = Rz(y) Ry(p) Rx(r).")
    @click.option("--end", "end_pose", type=FINITE, nargs=6, default=None, metavar="X Y Z R P Y", help="End pose (linear move: position linear, orientation by slerp).")
    @click.option("--arc", "via_pose", type=FINITE, nargs=6, default=None, metavar="X Y Z R P Y", help="Make it a circular arc through this pose's position (orientation slerped start to end).")
    @click.option("--file", "path_file", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None, help="Waypoint poses: .npy (N,4,4) or text with 16 numbers per line (a polyline).")
    @functools.wraps(f)
    def wrapper(start_pose, end_pose, via_pose, path_file, **kw):
        from .motion import ArcMove, LinearMove, path_from_file

        try:
            if path_file is not None:
                if start_pose or end_pose or via_pose:
                    raise click.UsageError("give either --file or --start/--end [--arc]")
                path = path_from_file(path_file, "--file")
            else:
                if start_pose is None or end_pose is None:
                    raise click.UsageError("give --start and --end (or --file)")
                T0 = pose_from_xyz_rpy(start_pose[:3], start_pose[3:])
                T1 = pose_from_xyz_rpy(end_pose[:3], end_pose[3:])
                if via_pose is not None:
                    path = ArcMove(T0, pose_from_xyz_rpy(via_pose[:3], via_pose[3:]), T1)
                else:
                    path = LinearMove(T0, T1)
        except ValueError as exc:
            # the file's errors name --file already; the arc's collinearity is --arc's
            raise click.BadParameter(str(exc), param_hint="--arc" if str(exc).startswith("arc") else None) from exc
        return f(path=path, **kw)

    return wrapper


# Work of track/plan, measured on the paper's robot (CPU time, kernels loaded): about 5 ms per
# global sample (exact IK, RK4 predictor and Newton corrector for every IKS; an arc near the z1
# axis: 436 samples in 2.0 s) and 26 ms per certified branch step (box chain, Krawczyk tests in
# arb; a 0.6-long line: 1132 steps in 30 s). An interactive command: refused above
# TRACK_MAX_SECONDS without --yes.
TRACK_SAMPLE_SECONDS = 0.006
TRACK_CERT_STEP_SECONDS = 0.026
TRACK_MAX_SECONDS = 120.0
TRACK_FOLD_SAMPLES = 32  # bisection of a count change down to fold_tol = 1e-9 (log2(1e-2 / 1e-9) ~ 23, with slack)


def estimate_track(robot: Transpressor, path, samples: int, max_step: float) -> tuple[int, int]:
    """``(global samples, branch steps)`` a track is expected to need, from the exact IK on its
    initial grid: between two samples, the largest joint motion of any IKS (to its nearest IKS at
    the next sample) over ``max_step`` halvings, plus a bisection where the count changes.

    A lower estimate in general (the tracker also refines where IKS come close), but it sees the
    ones that matter: a tiny ``max_step`` and paths where joints sweep fast (near the z1 axis).
    """
    from .motion.tracking import MAX_SAMPLES

    s = np.linspace(0.0, 1.0, int(samples))
    res = robot.ik_batch(path.poses(s), method="exact")
    total, steps = 0.0, 0.0
    for a, b in zip(res[:-1], res[1:]):
        need = 1.0
        if a.infinite or b.infinite or a.count != b.count:
            need += TRACK_FOLD_SAMPLES
        if a.count and b.count:
            d = np.abs(np.mod(a.q[:, None, :] - b.q[None, :, :] + np.pi, 2 * np.pi) - np.pi).max(axis=2)
            need = max(need, float(np.ceil(d.min(axis=1).max() / max_step)))
        total += need
        steps += need * max(a.count, b.count)
        if total > 10 * MAX_SAMPLES:
            break  # far beyond what the tracker allows: enough to refuse
    return int(total) + 1, int(steps)


def _check_track(robot, path, samples: int, max_step: float, certify: bool, yes: bool) -> None:
    """Refuse impossible bounds (naming the option) and, unless ``yes``, a track estimated long."""
    from .motion.tracking import MAX_SAMPLES, MIN_MAX_STEP

    if samples > MAX_SAMPLES:
        raise click.BadParameter(f"{samples} is more than {MAX_SAMPLES}, the most samples the tracker refines to "
                                 "(it adds samples where needed)", param_hint="--samples")
    if max_step < MIN_MAX_STEP:
        raise click.BadParameter(f"{max_step!r} rad is below {MIN_MAX_STEP:g} rad: finer than the tracker can match "
                                 "samples (1e-6 rad), and it would need millions of samples", param_hint="--max-step")
    if yes:
        return
    n, steps = estimate_track(robot, path, samples, max_step)
    if n > MAX_SAMPLES:
        raise OneLineError(f"the path needs about {n:,} samples at --max-step {max_step:g}, more than the tracker's "
                           f"{MAX_SAMPLES:,}: raise --max-step (or pass --yes to try)", exit_code=2)
    seconds = n * TRACK_SAMPLE_SECONDS + (steps * TRACK_CERT_STEP_SECONDS if certify else 0.0)
    check_size(f"tracking with about {n:,} samples and {steps:,} branch steps{' to certify' if certify else ''}",
               seconds, 3000.0 * steps + 1e6, False, "--samples, raise --max-step, or use --no-certify",
               max_seconds=TRACK_MAX_SECONDS)


def _track_progress(enabled: bool):
    """A ``progress(stage, done, total)`` for :func:`transpressor.motion.track` drawing tqdm bars
    on stderr, or ``None``: only on a terminal (never when stderr is piped, or with --json)."""
    import sys

    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    bars: dict = {}

    def progress(stage: str, done: float, total: float) -> None:
        for other in [k for k in bars if k != stage]:
            bars.pop(other).close()
        if stage not in bars:
            fmt = "{l_bar}{bar}| s = {n:.3f}" if stage == "tracking" else None
            bars[stage] = tqdm(total=total, desc=stage, file=sys.stderr, leave=False, bar_format=fmt,
                               unit="" if stage == "tracking" else "step")
        bar = bars[stage]
        bar.update(done - bar.n)  # redrawn at most every 0.1 s (tqdm's mininterval)
        if done >= total:
            bars.pop(stage).close()

    return progress


def tracking_options(f):
    """``--samples --max-step --no-certify --yes``; passed on as ``track_options``.

    Checks the bounds and the estimated work before tracking (:func:`_check_track`), and adds
    a progress display (:func:`_track_progress`) unless ``--json``.
    """

    @click.option("--samples", type=click.IntRange(min=2), default=101, show_default=True, help="Initial samples of s (refined adaptively).")
    @click.option("--max-step", type=FINITE, default=0.05, show_default=True, help="Largest joint motion (rad) between samples of a branch.")
    @click.option("--no-certify", is_flag=True, help="Skip the step certificates (every step is then 'sampled').")
    @click.option("--yes", is_flag=True, help="Run even when the estimated time is large.")
    @functools.wraps(f)
    def wrapper(samples, max_step, no_certify, yes, **kw):
        if max_step <= 0:
            raise click.BadParameter(f"{max_step:g} is not a positive number of radians", param_hint="--max-step")
        _check_track(kw["robot"], kw["path"], samples, max_step, not no_certify, yes)
        opts = {"samples": samples, "max_step": max_step, "certify": not no_certify,
                "progress": _track_progress(not kw.get("as_json"))}
        return f(track_options=opts, **kw)

    return wrapper


@main.command()
@robot_options
@cell_options
@tool_path_options
@tracking_options
@click.option("--json", "as_json", is_flag=True, help="Print the branches as JSON.")
@click.option(
    "--plot", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=output_file(IMAGE_SUFFIXES),
    help="Plot (.png, .svg or .pdf): joint angles and |det J| of every branch against s.",
)
def track(robot: Transpressor, path, track_options: dict, as_json: bool, plot: Path | None) -> None:
    """Every IKS branch along a tool path: folds, joint limits, certified steps."""
    from .motion import track as track_path
    from .motion.plot import plot_tracking

    try:
        T = track_path(robot, path, **track_options)
    except (ValueError, RuntimeError) as exc:
        raise click.ClickException(str(exc)) from exc
    click.echo(dumps(T.to_dict()) if as_json else T.summary())
    if plot is not None:
        plot_tracking(T, plot)
        click.echo(f"wrote {plot}", err=True)


@main.command()
@robot_options
@cell_options
@tool_path_options
@tracking_options
@click.option("--from", "start_q", type=FINITE, nargs=6, default=None, metavar="Q1 .. Q6", help="Start configuration: joint values (the URDF's with --urdf) of an IKS of the start pose; default: any.")
@click.option("--json", "as_json", is_flag=True, help="Print the plan as JSON.")
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=output_file((".npy", ".json")),
    help="Write the trajectory: .npy ((N, 6) joints) or .json (the plan); only for a feasible plan.",
)
@click.option(
    "--plot", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=output_file(IMAGE_SUFFIXES),
    help="Plot (.png, .svg or .pdf) of the branches with the plan drawn over them.",
)
@click.option(
    "--html", "html", type=click.Path(dir_okay=False, path_type=Path), default=None, callback=output_file((".html", ".htm")),
    help="Write a self-contained offline page that plays the plan (only for a feasible plan).",
)
def plan(robot: Transpressor, path, track_options: dict, start_q, as_json: bool, output: Path | None, plot: Path | None,
         html: Path | None) -> None:
    """A joint trajectory along a tool path, changing solution without a singularity where needed.

    An infeasible plan is a failure: its reason is the error (exit 1) and neither -o nor --html
    is written (an existing file is left as it was); --plot is still drawn, titled INFEASIBLE,
    to show where the plan stops.
    """
    from .motion import plan as plan_path

    try:
        # --from given to a few digits: snap to the IKS of the start pose within 1e-3 rad
        P = plan_path(robot, path, start="any" if start_q is None else np.array(start_q), start_tol=1e-3, **track_options)
    except (ValueError, RuntimeError) as exc:
        raise click.ClickException(str(exc)) from exc
    click.echo(dumps(P.to_dict()) if as_json else P.summary())
    _write_plan_outputs(robot, P, output, plot, html)


def _write_plan_outputs(robot: Transpressor, P, output: Path | None, plot: Path | None, html: Path | None) -> None:
    """``plan``'s files. A partial trajectory or page of an infeasible plan would look like
    success to whatever reads it next, so only a feasible plan writes them (each atomically);
    the infeasible one ends in an error naming the files left unwritten."""
    from .motion.plot import plot_tracking

    if plot is not None:
        title = None
        if not P.feasible:
            s = P.trajectory_s[np.isfinite(P.trajectory_s)] if P.segments else np.array([])
            covered = f"s in [{s.min():.4g}, {s.max():.4g}]" if s.size else "nothing"
            title = f"INFEASIBLE plan (covers {covered}): {P.reason}"[:200]
        plot_tracking(P.tracking, plot, plan=P, title=title)
        click.echo(f"wrote {plot}", err=True)
    if not P.feasible:
        unwritten = [str(f) for f in (output, html) if f is not None]
        also = f"; not written: {', '.join(unwritten)}" if unwritten else ""
        reason = P.reason if len(P.reason) <= 400 else P.reason[:400] + "... (the whole reason is in the plan above)"
        raise click.ClickException(f"the plan is infeasible: {reason}{also}")
    if output is not None:
        if output.suffix == ".npy":
            save_npy(output, P.trajectory)
        else:
            write_text(output, dumps(P.to_dict(), indent=1))
        click.echo(f"wrote {output}", err=True)
    if html is not None:
        from viz.scene import show_plan

        write_text(html, show_plan(robot, P).page())
        click.echo(f"offline plan viewer written to {html}", err=True)


if __name__ == "__main__":
    main()
