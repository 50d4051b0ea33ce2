"""Build hook: ship the validation scripts and the example cases inside the package.

Everything else is declared in pyproject.toml. ``rockdem validate`` runs the scripts of the
repository's ``validation/`` folder, which read scenes from ``cases/``; a plain
``pip install`` (no checkout beside it) must find both, so the wheel carries copies under
``rockdem/_data/validation`` and ``rockdem/_data/cases`` (the same relative layout, so the
scripts' ``Path(__file__).parents[1] / "cases"`` works in both places). The repository's
folders stay the sources: ``python validation/NAME.py`` works from a checkout as before.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
#: folder -> file patterns copied into rockdem/_data/<folder>
SHIPPED = {"validation": ("*.py",), "cases": ("*.toml", "*.csv")}


class BuildPyWithData(build_py):
    def run(self):
        super().run()
        for folder, patterns in SHIPPED.items():
            target = Path(self.build_lib) / "rockdem" / "_data" / folder
            target.mkdir(parents=True, exist_ok=True)
            for pattern in patterns:  # sub-folders too (cases/records, cases/ensembles)
                for src in sorted((HERE / folder).rglob(pattern)):
                    if "__pycache__" in src.parts:
                        continue
                    dest = target / src.relative_to(HERE / folder)
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(src, dest)


setup(cmdclass={"build_py": BuildPyWithData})
