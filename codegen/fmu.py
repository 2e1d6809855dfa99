"""The controller as an FMI 2.0 co-simulation FMU, rendered from the field table.

One variable list (:func:`variables`) gives both sides of the FMU, so they cannot disagree:

* ``modelDescription.xml`` (:func:`model_description`): parameters are the ``pcs_calibration``
  fields (tunable, with units and the limits of :func:`pcs.codegen.a2l.calibration_limits`),
  inputs the ``pcs_measurement`` and ``pcs_preview`` fields (stage ``i`` of a preview is
  ``NAME[i]``; min/max are the ranges ``pcs_step`` checks), outputs the ``pcs_output`` fields
  (discrete: they change at the controller's samples only); the default experiment's step is
  the control period;
* ``c_generated/fmu/pcs_fmu_vars.h`` (:func:`vars_header`): value reference -> record, causality,
  type and byte offset, the start values, and the GUID that the binary checks at instantiation.

``pcs export-fmu OUT.fmu --backend sqp|sqp-float`` (:func:`export_fmu`) zips the description with
the linux64 binary CMake built from ``c_generated/`` (target ``pcs_fmu`` / ``pcs_fmu_float``),
deterministically (sorted entries, fixed timestamps). The binary links the backend's objects of the
build tree it comes from: `pcs build`'s tree compiles the test-only fault hook in (PCS_TEST_HOOKS), which
the FMU's interface cannot reach; an FMU from a ``c_generated/``-only build has none.
"""

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from pcs.codegen.a2l import calibration_limits
from pcs.codegen.fields_c import RECORDS
from pcs.codegen.writers import c_real, plain_number
from pcs.design import fields as F
from pcs.errors import BuildError, PcsError
from pcs.outdir import atomic_file

__all__ = ["FmuVar", "variable_names", "variables", "guid", "model_description", "vars_header", "export_fmu", "FMU_BACKENDS",
           "MODEL_IDENTIFIER", "fmu_binary"]

MODEL_IDENTIFIER = "pcs_fmu"
#: Backends an FMU is built for: CMake target and the folder of its binary under the build tree.
FMU_BACKENDS = {"sqp": "pcs_fmu", "sqp-float": "pcs_fmu_float"}

_RECORD = {F.CALIBRATION: "PCS_FMU_CALIBRATION", F.MEASUREMENT: "PCS_FMU_MEASUREMENT",
           F.PREVIEW: "PCS_FMU_PREVIEW", F.OUTPUT: "PCS_FMU_OUTPUT"}
_STRUCT = {role: struct for struct, role, _, _ in RECORDS}
_CAUSALITY = {F.CALIBRATION: "parameter", F.MEASUREMENT: "input", F.PREVIEW: "input", F.OUTPUT: "output"}
_C_CAUSALITY = {"parameter": "PCS_FMU_PARAMETER", "input": "PCS_FMU_INPUT", "output": "PCS_FMU_OUTPUT_VAR"}


@dataclass(frozen=True)
class FmuVar:
    """One scalar variable of the FMU: a field of a record, or one element of an array field."""

    name: str
    vr: int
    causality: str
    field: F.Field
    index: int  # element of an array field (0 for a scalar)
    start: float
    lo: float
    hi: float

    @property
    def real(self):
        return self.field.ctype == "pcs_real"


def _output_start(f, i):
    """An output before the first sample: the hold command (not initialised, target at its maximum)."""
    from pcs.design.status import FALLBACK_BY_NAME, STATUS_BY_NAME

    hi = float(F.field("T_targ_max_C").default)
    return {"T_evap_targ_C": hi, "T_evap_targ_plan_C": hi, "status": STATUS_BY_NAME["NOT_INITIALISED"],
            "fallback": FALLBACK_BY_NAME["HOLD"]}.get(f.name, 0.0)


def _input_start(f):
    if f.neutral is not None:
        return float(f.neutral)
    lo, hi = f.range
    return min(max(0.0, lo), hi)


def variable_names(f, N):
    """The FMU variable names of field ``f`` (horizon ``N``): its name, or ``name[i]`` per element."""
    return [f.name] if f.length == 1 else [f"{f.name}[{i}]" for i in range(F.length(f, N))]


def variables(problem):
    """Every FMU variable, in value-reference order: parameters, inputs, outputs."""
    out = []
    calib = problem.calibration()
    for role in (F.CALIBRATION, F.MEASUREMENT, F.PREVIEW, F.OUTPUT):
        for f in F.of_role(role):
            for i, name in enumerate(variable_names(f, problem.N)):
                if role == F.CALIBRATION:
                    d = calib[f.name]
                    start = float(d if f.length == 1 else d[i])
                    lo, hi = calibration_limits(f)
                elif role == F.OUTPUT:
                    start, lo, hi = float(_output_start(f, i)), None, None
                else:
                    start, (lo, hi) = _input_start(f), f.range
                out.append(FmuVar(name, len(out), _CAUSALITY[role], f, i, start, lo, hi))
    return out


def guid(problem, vs=None):
    """The FMU's GUID: a hash of the interface (problem digest, field table, variable list; ``vs``:
    :func:`variables` of ``problem`` when the caller has them)."""
    vs = variables(problem) if vs is None else vs
    text = problem.digest() + F.table_digest() + "".join(f"{v.name}:{v.causality};" for v in vs)
    h = hashlib.sha256(text.encode()).hexdigest()
    return "{" + f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}" + "}"


def _unit(f):
    return None if f.unit == "-" or "," in f.unit else f.unit


def model_description(problem, backend, version):
    """Text of ``modelDescription.xml`` (FMI 2.0, co-simulation)."""
    if backend not in FMU_BACKENDS:
        raise PcsError(f"--backend: the FMU is built for {', '.join(FMU_BACKENDS)}, not {backend!r}")
    vs = variables(problem)
    units = sorted({u for v in vs if (u := _unit(v.field)) is not None})
    ts = plain_number(problem.Ts_s)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiModelDescription fmiVersion="2.0" modelName="pcs" guid="{guid(problem, vs)}" version="{version}"',
             f'  description="Precision Cooling Strategy NMPC (Wang et al., IEEE CCTA 2019), backend {backend}: '
             f'samples its inputs every {ts} s"',
             '  generationTool="pcs export-fmu" variableNamingConvention="structured" numberOfEventIndicators="0">',
             f'  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true"',
             '    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"',
             '    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>',
             "  <UnitDefinitions>", *[f'    <Unit name="{escape(u)}"/>' for u in units], "  </UnitDefinitions>",
             f'  <DefaultExperiment startTime="0" stepSize="{ts}"/>', "  <ModelVariables>"]
    for v in vs:
        f = v.field
        stage = f" (element {v.index})" if f.length != 1 else ""
        attrs = [f'name="{escape(v.name)}"', f'valueReference="{v.vr}"', f'causality="{v.causality}"']
        if v.causality == "parameter":
            attrs += ['variability="tunable"']
        elif v.causality == "output":
            attrs += ['variability="discrete"', 'initial="exact"']
        elif not v.real:
            attrs += ['variability="discrete"']
        attrs.append(f'description="{escape(f.doc + stage, {chr(34): "&quot;"})}"')
        typ = ["start=" + f'"{plain_number(v.start)}"']
        if v.lo is not None:
            typ += [f'min="{plain_number(v.lo)}"', f'max="{plain_number(v.hi)}"']
        if v.real and _unit(f) is not None:
            typ.append(f'unit="{escape(_unit(f))}"')
        tag = "Real" if v.real else "Integer"
        lines += [f"    <!-- {v.vr + 1} -->", f"    <ScalarVariable {' '.join(attrs)}>",
                  f"      <{tag} {' '.join(typ)}/>", "    </ScalarVariable>"]
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>",
              *[f'      <Unknown index="{v.vr + 1}" dependencies=""/>' for v in vs if v.causality == "output"],
              "    </Outputs>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def vars_header(problem, banner):
    """Text of ``fmu/pcs_fmu_vars.h``: the variable table the FMU's C uses (private to it)."""
    vs = variables(problem)
    rows = []
    for v in vs:
        f = v.field
        size = "pcs_real" if v.real else "int32_t"
        off = f"offsetof({_STRUCT[f.role]}, {f.name})" + (f" + {v.index}u * sizeof({size})" if f.length != 1 else "")
        typ = "PCS_FMU_REAL" if v.real else "PCS_FMU_INTEGER"
        rows.append(f"    {{{_RECORD[f.role]}, {_C_CAUSALITY[v.causality]}, {typ}, {off}}}, /* {v.vr}: {v.name} */")
    starts = ["    pcs_neutral_inputs(m, pv); /* the economic mode's inputs (pcs_fields.c) */"]
    for v in vs:
        if v.causality == "parameter" or (v.causality == "input" and v.field.neutral is not None):
            continue  # pcs_default_calibration; pcs_neutral_inputs
        rec = {F.MEASUREMENT: "m", F.PREVIEW: "pv", F.OUTPUT: "out"}[v.field.role]
        lhs = f"{rec}->{v.field.name}" + (f"[{v.index}]" if v.field.length != 1 else "")
        val = plain_number(v.start) if not v.real else c_real(v.start)
        starts.append(f"    {lhs} = {val};")
    return "\n".join([
        f"/* {banner} */",
        "#ifndef PCS_FMU_VARS_H", "#define PCS_FMU_VARS_H", "", "#include <stddef.h>", "", '#include "pcs_mpc.h"', "",
        f'#define PCS_FMU_GUID "{guid(problem, vs)}"', f"#define PCS_FMU_NVARS {len(vs)}", "",
        "enum { PCS_FMU_CALIBRATION, PCS_FMU_MEASUREMENT, PCS_FMU_PREVIEW, PCS_FMU_OUTPUT };",
        "enum { PCS_FMU_PARAMETER, PCS_FMU_INPUT, PCS_FMU_OUTPUT_VAR };",
        "enum { PCS_FMU_REAL, PCS_FMU_INTEGER };", "",
        "/* One variable: the record it lives in, its causality, its type, its byte offset in the record. */",
        "typedef struct pcs_fmu_var {", "    unsigned char record;", "    unsigned char causality;",
        "    unsigned char type;", "    size_t offset;", "} pcs_fmu_var;", "",
        "/* by value reference (modelDescription.xml's valueReference) */",
        "static const pcs_fmu_var pcs_fmu_vars[PCS_FMU_NVARS] = {", *rows, "};", "",
        "/* The start values of modelDescription.xml: inputs, and the outputs before the first sample (hold). */",
        "static void pcs_fmu_start_values(pcs_measurement *m, pcs_preview *pv, pcs_output *out)", "{",
        *starts, "}", "", "#endif /* PCS_FMU_VARS_H */", ""])


def fmu_binary(backend, build=None):
    """The FMU's shared library for ``backend`` in the CMake build tree."""
    from pcs.paths import build_dir

    return Path(build or build_dir()) / "c_generated" / "fmu" / backend / f"{MODEL_IDENTIFIER}.so"


def _zip_entry(zf, name, data, mode=0o644):
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.external_attr = mode << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    zf.writestr(info, data)


def export_fmu(out, backend="sqp", problem=None, build=None, force=False):
    """Write the FMU of ``backend`` to ``out`` (atomically); returns the path.

    Raises
    ------
    PcsError
        ``out`` exists (without ``force``) or is a folder; an unknown backend.
    BuildError
        The binary is not built (run ``pcs build``).
    """
    from pcs.codegen.cli import default_problem
    from pcs.codegen.export import api_version

    problem = problem or default_problem()
    out = Path(out)
    if out.is_dir():
        raise PcsError(f"{out}: is a folder; give the FMU's file name (e.g. pcs.fmu)")
    if out.exists() and not force:
        raise PcsError(f"{out}: exists; pcs does not overwrite it without --force")
    if out.suffix != ".fmu":
        raise PcsError(f"{out}: an FMU's file name ends in .fmu")
    xml = model_description(problem, backend, api_version())
    so = fmu_binary(backend, build)
    if not so.exists():
        raise BuildError(f"{so} not found: run `pcs build` (CMake target {FMU_BACKENDS[backend]})")
    binary, the_guid = so.read_bytes(), guid(problem)
    if the_guid.encode() not in binary:
        raise BuildError(f"{so} was built from another generation of c_generated/ (its GUID is not "
                         f"{the_guid}): run `pcs build`")
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(out) as tmp, zipfile.ZipFile(tmp, "w") as zf:
        _zip_entry(zf, "binaries/linux64/" + so.name, binary, 0o755)
        _zip_entry(zf, "modelDescription.xml", xml.encode("utf-8"))
    return out
