"""Old flat module paths (``atl_ocp.solve``, ``atl_ocp.model``, ...) as aliases of the new ones.

Kept for one release after the layout by layer (0.2.0): ``import
atl_ocp.solve`` gives the very module ``atl_ocp.solving.loop.solve``. New code
should import from the subpackages.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

#: Old module path -> new module path.
ALIASES: dict[str, str] = {
    "atl_ocp.model": "atl_ocp.physics.loop",
    "atl_ocp.collocation": "atl_ocp.ocp.collocation",
    "atl_ocp.problem": "atl_ocp.problems.loop",
    "atl_ocp.reduced": "atl_ocp.ocp.reduced",
    "atl_ocp.newton": "atl_ocp.ocp.newton",
    "atl_ocp.solve": "atl_ocp.solving.loop.solve",
    "atl_ocp.continuation": "atl_ocp.solving.loop.continuation",
    "atl_ocp.energy": "atl_ocp.analysis.energy",
    "atl_ocp.energy_release": "atl_ocp.analysis.energy_release",
    "atl_ocp.stability": "atl_ocp.analysis.stability",
    "atl_ocp.contact": "atl_ocp.analysis.contact",
    "atl_ocp.crosscheck": "atl_ocp.analysis.crosscheck",
    "atl_ocp.gamma_table": "atl_ocp.statespace.gamma_table",
    "atl_ocp.adhesion": "atl_ocp.statespace.adhesion",
    "atl_ocp.paths": "atl_ocp.statespace.paths",
    "atl_ocp.experiments": "atl_ocp.statespace.experiments",
    "atl_ocp.image": "atl_ocp.images.reading",
    "atl_ocp.render": "atl_ocp.images.render",
    "atl_ocp.plotting_image": "atl_ocp.plotting.image",
    "atl_ocp.plotting_paths": "atl_ocp.plotting.paths",
    "atl_ocp.plotting_state": "atl_ocp.plotting.state",
    "atl_ocp.commands": "atl_ocp.cli",
}


class _AliasLoader:  # the loader protocol (not importlib.abc.Loader: importing importlib.abc costs ~25 ms)
    def __init__(self, target: str) -> None:
        self.target = target

    def create_module(self, spec):  # the target module itself stands in for the alias
        return importlib.import_module(self.target)

    def exec_module(self, module) -> None:
        pass


class _AliasFinder:  # the meta path finder protocol
    def find_spec(self, fullname, path=None, target=None):
        new = ALIASES.get(fullname)
        if new is None and fullname.startswith("atl_ocp.commands."):
            new = "atl_ocp.cli." + fullname.rsplit(".", 1)[1]
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(new))


def install() -> None:
    """Put the alias finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _AliasFinder())
