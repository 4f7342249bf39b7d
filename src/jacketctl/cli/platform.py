"""``jacketctl platform import``: modal data of a structural model -> a preset file
(:mod:`jacketctl.model.modal_import`; format in docs/platform.md)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from ..io.tomlfile import parse_toml
from .args import UserError, parse_scalar


def add_parser(sub: Any) -> None:
    """``jacketctl platform``: its subcommands and options."""
    p = sub.add_parser("platform", help="your own platform: import modal data of a "
                       "structural model into a preset file")
    psub = p.add_subparsers(dest="platform_cmd", metavar="ACTION", required=True,
                            parser_class=type(p))
    q = psub.add_parser("import", help="modes CSV or TOML (frequencies, damping, shapes at "
                        "named nodes, modal masses) -> preset file (docs/platform.md)")
    q.add_argument("modes", metavar="MODES.csv|MODES.toml",
                   help="modal data, CSV or (a .toml name) TOML (docs/platform.md)")
    q.add_argument("--out", required=True, metavar="FILE.toml",
                   help="preset file to write (its directory must exist); with leg@Z nodes "
                   "also FILE-jacket.toml next to it (the wave force's mode shapes)")
    q.add_argument("--mT", required=True, metavar="KG[,...]",
                   help="TMD mass, kg (several TMDs: one for all, or one per TMD)")
    q.add_argument("--wT", required=True, metavar="RAD/S[,...]",
                   help="TMD natural frequency, rad/s (several TMDs: one for all, or one "
                   "per TMD)")
    q.add_argument("--xiT", required=True, metavar="XI[,...]",
                   help="TMD damping ratio (several TMDs: one for all, or one per TMD)")
    q.add_argument("--KT", default=None, metavar="N/M[,...]",
                   help="TMD stiffness, N/m (default: mT wT^2)")
    q.add_argument("--CT", default=None, metavar="NS/M[,...]",
                   help="TMD damping, N s/m (default: 2 xiT wT mT)")
    q.add_argument("--duration", default="200", metavar="S",
                   help="the preset's default run length, s (default 200)")
    q.add_argument("--mu", default="0.8", metavar="MU",
                   help="bound of the motion-dependent force, eq. (5) (default 0.8)")
    q.add_argument("--name", default=None, help="preset name (default: the file's stem)")
    q.add_argument("--jacket-template", default=None, metavar="FILE",
                   help="jacket description whose [wave] and [jacket] constants (water depth, "
                   "current, legs, diameter, Cd, Cm) the written jacket file takes (default: "
                   "the packaged jacket_paper.toml)")
    q.add_argument("--force", action="store_true", help="overwrite existing files")
    q.add_argument("--json", action="store_true", help="print strict JSON with stable keys")


def _per_tmd_values(text: str | None, what: str, **kw):
    """A value (every TMD) or a comma list (one per TMD): a float, a list, or None."""
    if text is None or "," not in text:
        return parse_scalar(text, what, **kw)
    return [parse_scalar(t, f"{what} (entry {i + 1})", **kw)
            for i, t in enumerate(text.split(","))]


def cmd_platform(args) -> dict[str, Any]:
    """Run ``jacketctl platform ACTION``."""
    import tomli_w

    from ..model.modal_import import (
        ModalImportError,
        jacket_document,
        preset_document,
        read_modes,
    )
    from ..model.presets import ConfigError, load_preset_file

    out = Path(args.out).expanduser()
    if out.suffix.lower() != ".toml":
        raise UserError(f"--out: expected a .toml file, got {out}")
    if not out.parent.is_dir():
        raise UserError(f"--out: directory does not exist: {out.parent}")
    tmd = {k: _per_tmd_values(getattr(args, k), f"--{k}", positive=True) for k in ("mT", "wT")}
    tmd["xiT"] = _per_tmd_values(args.xiT, "--xiT", nonnegative=True)
    tmd["KT"] = _per_tmd_values(args.KT, "--KT", positive=True)
    tmd["CT"] = _per_tmd_values(args.CT, "--CT", nonnegative=True)
    duration = parse_scalar(args.duration, "--duration", positive=True)
    mu = parse_scalar(args.mu, "--mu", positive=True)
    modes = read_modes(args.modes)  # by extension; ModalImportError (ValueError): exit 2
    for k, v in tmd.items():  # one value per TMD, or one for all
        if isinstance(v, list) and len(v) != modes.n_tmds:
            raise UserError(f"--{k}: {len(v)} values for {modes.n_tmds} TMD"
                            f"{'s' if modes.n_tmds > 1 else ''} (give one value, or one per "
                            "TMD column of the modes file)")
    platform = modes.platform(**tmd)
    jacket_path = out.with_name(out.stem + "-jacket.toml") if modes.legs else None
    for p in (out, jacket_path):
        if p is not None and p.exists() and not args.force:
            raise UserError(f"{p}: exists (give --force to overwrite)")
    name = args.name or out.stem
    if jacket_path is not None:
        if args.jacket_template is None:
            text = (resources.files("jacketctl") / "data" / "jacket_paper.toml").read_bytes()
            src = "jacket_paper.toml"
        else:
            src = args.jacket_template
            try:
                text = Path(src).read_bytes()
            except OSError as e:
                raise UserError(f"--jacket-template: cannot read {src}: {e.strerror}") from None
        template = parse_toml(text, src, UserError)
        jdoc = jacket_document(modes, template)
    doc = preset_document(modes, platform, name=name, duration_s=duration, mu=mu,
                          source=None if jacket_path is None else jacket_path.name,
                          description=f"imported from {Path(args.modes).name} "
                          f"({modes.n_modes} modes)")
    header = (f"# written by jacketctl platform import from {Path(args.modes).name}; "
              "shapes mass-normalised (phi = psi / sqrt(modal mass))\n")
    if jacket_path is not None:
        jacket_path.write_text(header + tomli_w.dumps(jdoc), encoding="utf-8")
    out.write_text(header + tomli_w.dumps(doc), encoding="utf-8")
    try:  # what was written must load: a check, not a formality
        preset = load_preset_file(out)
    except (ConfigError, ModalImportError) as e:
        raise UserError(f"{out}: the written preset does not load: {e}") from None
    payload = {"preset": str(out), "jacket": None if jacket_path is None else str(jacket_path),
               "name": preset.name, "n_modes": preset.platform.n_modes,
               "params": preset.platform.to_flat(), "modal_mass_kg": list(modes.modal_mass),
               "floor_names": list(preset.platform.floor_names)}
    if not args.json:
        print(f"wrote {out} ({modes.n_modes} modes" + (f", wave mode shapes in "
              f"{jacket_path})" if jacket_path else ")"))
    return payload
