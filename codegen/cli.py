"""``pcs codegen`` and ``pcs build``."""

import subprocess
import sys

from pcs.design.problem import MpcProblem
from pcs.errors import BuildError
from pcs.log import get, shown
from pcs.paths import build_dir, project_root

__all__ = ["register", "cmake_build", "default_problem"]

log = get("codegen")


def default_problem():
    """The problem ``c_generated/`` is rendered from: the paper's NMPC.

    gamma is runtime calibration (the ``plant`` preset is passed at init),
    so the generated C does not depend on the identified values.
    """
    return MpcProblem()


def cmd_codegen(args):
    from pcs.codegen.export import check, generate  # here, not at the top: every `pcs` command would import CasADi

    problem = default_problem()
    log.info("rendering the problem with CasADi %s's code generator%s ...", __import__("casadi").__version__,
             " (check only)" if args.check else "")
    if args.check:
        diff = check(problem)
        if diff:
            print("c_generated/ differs from a fresh regeneration: " + ", ".join(diff), file=sys.stderr)
            return 1
        print("c_generated/ is up to date")
        return 0
    out = generate(problem)
    print(f"wrote {shown(out)}")
    return 0


def cmake_build(build=None, options=(), jobs=2, quiet=False):
    """Configure and build the C with CMake; return the build folder.

    Raises
    ------
    BuildError
        CMake failed (its output is in the message).
    """
    build = build or build_dir()
    cmds = [
        # the project's test build: the fault-injection hook compiled in (c_generated/ alone leaves it out)
        ["cmake", "-S", str(project_root()), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release", "-DPCS_TEST_HOOKS=ON",
         *options],
        ["cmake", "--build", str(build), "-j", str(jobs)],
    ]
    import re

    from pcs.progress import bar

    for what, cmd in zip(("configuring", "compiling"), cmds):
        if not quiet:
            log.info("CMake: %s %s ...", what, shown(build))
        out = []
        with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) as proc, \
                bar(f"CMake {what}", 100, unit="%") as progress:
            done = 0
            for line in proc.stdout:
                out.append(line)
                m = re.match(r"\[\s*(\d+)%\]", line)  # make's "[ 42%] Building C object ..."
                if m and int(m.group(1)) > done:
                    progress.update(int(m.group(1)) - done)
                    done = int(m.group(1))
        text = "".join(out)
        if proc.returncode != 0:
            raise BuildError(f"{' '.join(cmd)} failed:\n{text[-8000:]}")
        log.debug("%s\n%s", " ".join(cmd), text)
        if not quiet and text.strip():
            log.info("%s", text.strip().splitlines()[-1])
    return build


def register(sub):
    """Add ``codegen`` to the command line (``pcs build`` is in :mod:`pcs.commands`)."""
    p = sub.add_parser("codegen", help="regenerate c_generated/ from the problem description")
    p.add_argument("--check", action="store_true", help="only check that c_generated/ is up to date")
    p.set_defaults(func=cmd_codegen)

    from pcs.codegen.fmu import FMU_BACKENDS

    p = sub.add_parser("export-fmu", help="the controller as an FMI 2.0 co-simulation FMU (linux64), from the "
                                          "binary `pcs build` made")
    p.add_argument("out", metavar="OUT.fmu", help="the FMU file to write (refused if it exists, unless --force)")
    p.add_argument("--backend", default="sqp", choices=tuple(FMU_BACKENDS),
                   help=f"optimiser inside the FMU: {', '.join(FMU_BACKENDS)} (default sqp)")
    p.add_argument("--force", action="store_true", help="replace OUT.fmu if it exists")
    p.set_defaults(func=cmd_export_fmu)


def cmd_export_fmu(args):
    """``pcs export-fmu OUT.fmu``: zip modelDescription.xml with the built binary."""
    from pcs.codegen.fmu import export_fmu, variables

    out = export_fmu(args.out, args.backend, force=args.force)
    n = len(variables(default_problem()))
    print(f"wrote {shown(out)} (FMI 2.0 co-simulation, backend {args.backend}, {n} variables, linux64)")
    return 0
