"""What an install ships: every module is in a package setuptools finds, the license with it."""

from pathlib import Path


ROOT = Path(__file__).resolve().parent.parent


def test_every_folder_with_python_code_is_a_package():
    from setuptools import find_packages  # 0.2 s: here, not when pytest collects this file

    found = set(find_packages(str(ROOT), include=["wmr_cosim*"]))
    folders = {p.parent for p in (ROOT / "wmr_cosim").rglob("*.py") if "__pycache__" not in p.parts}
    expected = {".".join(f.relative_to(ROOT).parts) for f in folders}
    assert expected <= found, sorted(expected - found)


def test_component_readmes_are_package_data():
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "*.md" in config["tool"]["setuptools"]["package-data"]["*"]
    for name in ("plant", "pifc", "planner", "disturbance"):
        assert (ROOT / "wmr_cosim" / "components" / f"{name}_fmu" / "README.md").is_file()


def test_the_license_declared_ships_with_the_package():
    """The metadata names the license by its SPDX expression and carries its text (PEP 639)."""
    from importlib.metadata import distribution

    dist = distribution("wmr-cosim")
    assert dist.metadata["License-Expression"] == "MIT"
    assert dist.metadata.get_all("License-File") == ["LICENSE"]
    shipped = next(f for f in dist.files if f.name == "LICENSE")
    assert shipped.read_text() == (ROOT / "LICENSE").read_text()
    assert (ROOT / "LICENSE").read_text().startswith("MIT License\n")
