"""The Docker image installs the Python packages the code needs, in versions it needs (issue 22 item 10).

No Docker engine is needed: the Dockerfile is parsed. The project's needs are the run-time requirements
(``install_requires``) of the packages the image copies, pinned in requirements.txt (what the venv's tests
run with). Each must come either from pip, pinned as requirements.txt pins it (or from a requirements file
of docker/ that does), or from an Ubuntu 24.04 (noble) package whose version has the major version of the
pin (for 0.x versions: the minor too). Ubuntu's python3-pydantic is 1.10 while the code needs pydantic 2
(``Discriminator``, ``Tag``): the image must not take it from apt.
"""

from __future__ import annotations

import ast
import re
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCKERFILE = ROOT / "docker" / "Dockerfile"

#: Versions of the python3-* packages in Ubuntu 24.04 (noble, the base of ros:jazzy-ros-base), from
#: packages.ubuntu.com/noble (release pocket).
NOBLE_VERSIONS = {
    "numpy": "1.26.4",
    "scipy": "1.11.4",
    "pyyaml": "6.0.1",
    "pydantic": "1.10.14",
    "zstandard": "0.22.0",
    "lz4": "4.0.2",
    "matplotlib": "3.6.3",
    "dask": "2024.1.1",
    "distributed": "2024.1.1",
    "mcap": None,  # not packaged
    "rosbags": None,
    "pyarrow": None,
    "threadpoolctl": "3.1.0",
}
#: Packages the image may take older than the pin from apt, and why.
APT_DESPITE_PIN = {
    "numpy": "ROS 2 Jazzy's message packages (rosidl_generator_py C extensions) are built against Ubuntu's "
    "NumPy 1.x; a NumPy 2 from pip would make them fail to import",
}
#: apt names whose PyPI name is not the rest of the apt name.
APT_ALIASES = {"yaml": "pyyaml"}


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_name(text: str) -> str:
    return _normal(re.split(r"[<>=!~\[; ]", text.strip(), maxsplit=1)[0])


def _pins(path: Path) -> dict:
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==", 1)
            out[_requirement_name(name)] = version.strip()
    return out


def _install_requires(setup_py: Path) -> list:
    tree = ast.parse(setup_py.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            return [_requirement_name(ast.literal_eval(e)) for e in node.value.elts]
    return []


def _run_commands(text: str) -> list:
    """Every shell word list of the Dockerfile's RUN instructions (continuations joined, split at && and ;)."""
    joined = re.sub(r"\\\n", " ", text)
    out = []
    for line in joined.splitlines():
        line = line.strip()
        if not line.upper().startswith("RUN "):
            continue
        lexer = shlex.shlex(line[4:], posix=True, punctuation_chars=True)
        lexer.whitespace_split = True
        words: list[str] = []
        for token in lexer:
            if token in ("&&", ";", "||", "|", ">", "<"):
                if words:
                    out.append(words)
                words = []
            else:
                words.append(token)
        if words:
            out.append(words)
    return out


def image_packages(dockerfile: Path = DOCKERFILE):
    """(apt python3-* packages as PyPI names, {pip package: pinned version or None})."""
    apt, pip = set(), {}
    for words in _run_commands(dockerfile.read_text()):
        if words[:2] == ["apt-get", "install"]:
            for w in words[2:]:
                if w.startswith("python3-") and w != "python3-pip":
                    name = w.removeprefix("python3-")
                    apt.add(_normal(APT_ALIASES.get(name, name)))
        elif words[0] in ("pip", "pip3") and "install" in words:
            args = words[words.index("install") + 1 :]
            i = 0
            while i < len(args):
                a = args[i]
                if a in ("-r", "--requirement"):
                    pip.update(_pins(_image_path(dockerfile, args[i + 1])))
                    i += 2
                    continue
                if a in ("-c", "--constraint"):
                    i += 2
                    continue
                if not a.startswith("-"):
                    name, _, version = a.partition("==")
                    pip[_requirement_name(name)] = version or None
                i += 1
    return apt, pip


def _image_path(dockerfile: Path, path_in_image: str) -> Path:
    """A requirements file the image reads: the file COPYed to that path, as it is in the repository."""
    for line in dockerfile.read_text().splitlines():
        words = line.split()
        if len(words) == 3 and words[0].upper() == "COPY" and words[2] == path_in_image:
            return ROOT / words[1]
    raise AssertionError(f"{dockerfile}: pip reads {path_in_image}, which no COPY puts into the image")


def project_requirements() -> set:
    """The run-time requirements of every package the image copies (setuptools aside)."""
    copied = []
    for line in DOCKERFILE.read_text().splitlines():
        words = line.split()
        if len(words) == 3 and words[0].upper() == "COPY" and (ROOT / words[1] / "setup.py").is_file():
            copied.append(ROOT / words[1] / "setup.py")
    assert copied, "the Dockerfile copies no package with a setup.py"
    return {r for p in copied for r in _install_requires(p)} - {"setuptools"}


def _major(version: str) -> tuple:
    parts = [int(x) for x in re.findall(r"\d+", version)[:2]]
    return tuple(parts[:2]) if parts and parts[0] == 0 else tuple(parts[:1])


def test_the_image_provides_every_python_requirement_of_the_project():
    apt, pip = image_packages()
    missing = sorted(r for r in project_requirements() if r not in apt and r not in pip)
    assert not missing, f"{DOCKERFILE}: installs neither from apt nor pip: {missing}"


def test_pip_installs_in_the_image_are_pinned_as_the_venv_pins_them():
    pins = _pins(ROOT / "requirements.txt")
    _, pip = image_packages()
    wrong = {name: (version, pins.get(name)) for name, version in pip.items() if version != pins.get(name)}
    assert not wrong, f"{DOCKERFILE}: pip pins (image, requirements.txt) differ: {wrong}"


def test_apt_packages_have_the_major_version_the_project_pins():
    pins = _pins(ROOT / "requirements.txt")
    apt, _ = image_packages()
    too_old = {}
    for name in sorted(apt & project_requirements()):
        ubuntu = NOBLE_VERSIONS.get(name)
        assert ubuntu is not None, f"{DOCKERFILE}: python3-{name}: no Ubuntu noble version known to this test"
        if name in APT_DESPITE_PIN:
            continue
        if name in pins and _major(ubuntu) != _major(pins[name]):
            too_old[name] = f"Ubuntu noble has {ubuntu}, requirements.txt pins {pins[name]}"
    assert not too_old, f"{DOCKERFILE}: apt packages of another major version than the code needs: {too_old}"


def test_the_parser_sees_what_a_dockerfile_installs(tmp_path):
    """The checks above can fail: a Dockerfile with Ubuntu's pydantic is caught."""
    fake = tmp_path / "Dockerfile"
    fake.write_text(
        "FROM x\nRUN apt-get update && apt-get install -y \\\n    python3-pydantic python3-yaml \\\n"
        "    && pip3 install --break-system-packages mcap==1.6.0 rosbags\n"
    )
    apt, pip = image_packages(fake)
    assert apt == {"pydantic", "pyyaml"} and pip == {"mcap": "1.6.0", "rosbags": None}
    assert _major(NOBLE_VERSIONS["pydantic"]) != _major(_pins(ROOT / "requirements.txt")["pydantic"])
