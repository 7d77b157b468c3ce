"""The FMUs of a mutation run built once, for all its mutant processes (docs/mutation.md).

mutmut runs the tests that reach a mutant in a process forked for it, so every session fixture
and every test that builds FMUs into a fresh folder builds them again: four FMUs, each with its
compiled loader, 4 s or more a time (4.3 s here, untraced). The build (``wmr_cosim.components``) is not under mutation
and an FMU carries its own copy of the core, which a mutant never reaches (docs/mutation.md), so
under mutmut :func:`use_build_store` makes ``build_fmu`` build into :data:`STORE` (inside
``mutants/``, removed with it) and copy that FMU to where it was asked for. The store's build is
skipped when its FMU is current (the fingerprint of ``wmr_cosim.components.build``), so a
changed source is built again. What a copy does not give: a GUID of its own per build (every
copy has the store's), and a new digest to unpack (the FMU is unpacked once per run).
A forced build builds.
"""

import shutil
from pathlib import Path

STORE = Path(__file__).resolve().parent.parent / ".wmr_cosim_mutation"  # mutants/ under mutmut


def use_build_store():
    from wmr_cosim.components import build

    built = build.build_fmu

    def build_fmu(name, out_dir, force=False, fmi=2):
        if force:
            return built(name, out_dir, force=True, fmi=fmi)
        stored = built(name, STORE / f"fmi{fmi}", fmi=fmi)
        target = build.fmu_path(out_dir, name)
        if target.exists() and build.fingerprint_in(target) == build.fingerprint_in(stored.path):
            return build.BuildResult(target, built=False, warning=stored.warning)
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f".{target.name}.part")
        shutil.copyfile(stored.path, partial)
        partial.replace(target)
        return build.BuildResult(target, built=True, warning=stored.warning)

    build.build_fmu = build_fmu
