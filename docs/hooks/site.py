"""mkdocs hook (``mkdocs.yml``, ``hooks:``): adds the generated pages and the example
notebooks to the site at build time, so that none of them is a checked-in copy.

- the scenario keys, the engine options and the list of bundled scenarios, from the code
  (``reference_pages.py``), and the gallery, from its list of figures (``gallery.py``; its
  images are ``docs/gallery/*.png``, which ``make gallery`` redraws); their paths in the
  site are ``generated_pages.py``'s;
- the results page, the README's results sections (``readme_results.py``);
- ``examples/*.ipynb`` from the repository's ``examples/`` folder, rendered by mkdocs-jupyter
  (which is why this hook runs before the plugins' own ``on_files``);
- ``build/api-tree``: the package as its module names lay it out, for the API page (below).
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import generated_pages as pages
from gallery import gallery_page
from mkdocs.config.defaults import MkDocsConfig
from mkdocs.plugins import event_priority
from mkdocs.structure.files import File, Files
from readme_results import results_page
from reference_pages import engine_options_page, scenario_keys_page, scenario_list_page

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
#: where mkdocstrings (mkdocs.yml, ``paths``) reads the package from
API_TREE = ROOT / "build" / "api-tree"

#: generated page (path inside the site) -> the function that writes its markdown
PAGES = {
    pages.SCENARIO_KEYS: scenario_keys_page,
    pages.ENGINE_OPTIONS: engine_options_page,
    pages.SCENARIO_LIST: scenario_list_page,
    pages.GALLERY: gallery_page,
    pages.RESULTS: results_page,
}
assert set(PAGES) == set(pages.GENERATED_PAGES)


def api_tree(tree: Path = API_TREE) -> Path:
    """A tree of links in which every module lies where its name says.

    griffe (mkdocstrings) finds a module by its path, but pendulab's subpackages live in
    top-level folders (``[tool.setuptools.package-dir]`` of pyproject.toml: ``pendulab.models``
    in ``models/``); the tree puts a link to each of those folders inside ``pendulab/``.
    """
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    folders = {name: ROOT / folder for name, folder in setuptools["package-dir"].items()}
    shutil.rmtree(tree, ignore_errors=True)
    for name in sorted(folders, key=lambda n: n.count(".")):
        place = tree.joinpath(*name.split("."))
        if place.exists():
            continue  # inside a folder linked already (pendulab.analysis.sweep)
        if "." not in name:
            # the top package: a real folder of links, so that its subpackages' links go
            # into the tree and not into the source folder
            place.mkdir(parents=True)
            for entry in folders[name].iterdir():
                (place / entry.name).symlink_to(entry)
        else:
            place.symlink_to(folders[name], target_is_directory=True)
    return tree


@event_priority(100)  # before mkdocstrings reads its paths
def on_config(config: MkDocsConfig) -> MkDocsConfig:
    api_tree()
    return config


@event_priority(100)  # before mkdocs-jupyter collects the notebooks
def on_files(files: Files, config: MkDocsConfig) -> Files:
    for path, page in PAGES.items():
        files.append(File.generated(config, path, content=page()))
    for notebook in sorted(EXAMPLES.glob("*.ipynb")):
        files.append(File(f"examples/{notebook.name}", src_dir=str(ROOT),
                          dest_dir=config.site_dir, use_directory_urls=config.use_directory_urls))
    return files
