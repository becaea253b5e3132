#!/usr/bin/env python3
"""Build and install an interface package (gripper_msgs, or another) into a Python venv.

On a normal ROS 2 install, ``colcon build`` runs ``rosidl_generate_interfaces`` from
CMakeLists.txt. The ROS 2 wheels on the package index ship the same rosidl generators but
no colcon, so this script does the same job by hand:

1. translate the .msg/.srv/.action files to .idl and hash their type descriptions;
2. run the C, typesupport (C, introspection, Fast DDS) and Python generators;
3. compile the five shared libraries and three Python extension modules with gcc/g++,
   each linked against the matching libraries of its interface dependencies;
4. install them into the venv prefix in the layout ament and ros2cli expect.

The package is a folder with msg/, srv/, action/ and a package.xml; its name and its
interface dependencies (the ``<depend>`` entries) are read from the package.xml, so one script
builds gripper_msgs (this folder, the default) and the venv copy of control_msgs
(``--source-dir control_msgs_venv --unless-installed``: skipped when a control_msgs that this
script did not build is importable or on the ament index, as on a ROS install).

Usage: ``python venv_build.py --prefix $VIRTUAL_ENV [--source-dir DIR] [--build-dir DIR]``.
A malformed interface file makes this script exit non-zero with the generator's error message.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib.util
import json
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ElementTree

HERE = pathlib.Path(__file__).resolve().parent
INTERFACE_DIRS = ('msg', 'srv', 'action')


@dataclasses.dataclass(frozen=True)
class Package:
    """An interface package to build: its name and the interface packages it depends on
    (package.xml ``<depend>``; service_msgs is needed by every .srv, action_msgs and
    unique_identifier_msgs by every .action)."""

    name: str
    source: pathlib.Path
    dependencies: tuple[str, ...]

    @classmethod
    def from_source(cls, source: pathlib.Path) -> Package:
        root = ElementTree.parse(source / 'package.xml').getroot()
        return cls(name=root.findtext('name').strip(), source=source,
                   dependencies=tuple(d.text.strip() for d in root.findall('depend')))

    @property
    def stamp_name(self) -> str:
        return f'{self.name}.build-stamp'


def interface_files(source: pathlib.Path) -> list[pathlib.Path]:
    files: list[pathlib.Path] = []
    for sub in INTERFACE_DIRS:
        files.extend(sorted((source / sub).glob(f'*.{sub}')))
    return files


def source_digest(source: pathlib.Path, files: list[pathlib.Path]) -> str:
    digest = hashlib.sha256()
    for path in [*files, source / 'package.xml', pathlib.Path(__file__).resolve()]:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def run(cmd: list[str], package: Package) -> None:
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        sys.stderr.write(' '.join(cmd) + '\n' + result.stdout + result.stderr)
        raise SystemExit(f'venv_build: compiling {package.name} failed (command above)')


def installed_elsewhere(package: Package, prefix: pathlib.Path) -> str | None:
    """Where a ``package`` this script did not build is installed (importable, or on the
    ament index of AMENT_PREFIX_PATH), or None."""
    if (prefix / 'share' / package.name / package.stamp_name).exists():
        return None     # ours: rebuild it when its sources change
    spec = importlib.util.find_spec(package.name)
    if spec is not None:
        return str(spec.origin or next(iter(spec.submodule_search_locations or []), '?'))
    for root in filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)):
        marker = pathlib.Path(root) / 'share' / 'ament_index' / 'resource_index' / 'packages'
        if (marker / package.name).exists():
            return root
    return None


def type_description_tuples(idl_interface_files: list[str],
                            type_description_files: list) -> list[str]:
    """'<idl path>:<type description .json>' per .idl, for the C generator.

    rosidl_cli's own helper (build_type_description_tuples) pairs them by file stem alone, so
    control_msgs' msg/GripperCommand and action/GripperCommand would both get the first
    description found (the action's generation then fails); CMake's rosidl_generate_interfaces
    pairs them by folder and stem, as here."""
    from rosidl_cli.command.helpers import interface_path_as_tuple
    by_key = {pathlib.Path(f).with_suffix('').parts[-2:]: str(f)
              for f in type_description_files}
    tuples = []
    for idl_file in idl_interface_files:
        _, path = interface_path_as_tuple(idl_file)
        key = pathlib.Path(path).with_suffix('').parts[-2:]
        if key not in by_key:
            raise ValueError(f'Type description file not found for {idl_file}')
        tuples.append(f'{path}:{by_key[key]}')
    return tuples


def generate(package: Package, prefix: pathlib.Path, out: pathlib.Path,
             files: list[pathlib.Path]) -> dict:
    """Run the rosidl generators; return the lists of generated files per generator."""
    import rosidl_generator_c.cli
    from rosidl_cli.command.translate.api import translate
    from rosidl_generator_c.cli import GenerateC
    from rosidl_generator_py.cli import GeneratePython
    from rosidl_typesupport_c.cli import GenerateCTypesupport
    from rosidl_typesupport_fastrtps_c.cli import GenerateFastRTPSCTypesupport
    from rosidl_typesupport_introspection_c.cli import GenerateIntrospectionCTypesupport

    rosidl_generator_c.cli.build_type_description_tuples = type_description_tuples
    share = prefix / 'share'
    name, source = package.name, package.source
    include_paths = [str(share / dep) for dep in package.dependencies]
    relative = [f'{source}:{f.relative_to(source)}' for f in files]
    idl_files = translate(
        package_name=name, interface_files=relative, include_paths=include_paths,
        output_format='idl', output_path=out / 'idl')
    typesupports = ['rosidl_typesupport_fastrtps_c', 'rosidl_typesupport_introspection_c']
    generated = {
        'c': GenerateC('c').generate(name, idl_files, include_paths, out / 'c' / name),
        'typesupport_c': GenerateCTypesupport('ts_c', typesupport_implementations=typesupports)
        .generate(name, idl_files, include_paths, out / 'typesupport_c' / name),
        'introspection_c': GenerateIntrospectionCTypesupport('intro').generate(
            name, idl_files, include_paths, out / 'introspection_c' / name),
        'fastrtps_c': GenerateFastRTPSCTypesupport('fastrtps').generate(
            name, idl_files, include_paths, out / 'fastrtps_c' / name),
        'py': GeneratePython('py', typesupport_implementations=[
            'rosidl_typesupport_c', *typesupports]).generate(
            name, idl_files, include_paths, out / 'py' / name),
    }
    generated['idl'] = [pathlib.Path(p.split(':', 1)[0]) / p.split(':', 1)[1] for p in idl_files]
    return generated


def sources(files, suffixes) -> list[str]:
    return sorted(str(f) for f in files if str(f).endswith(suffixes))


def compile_all(package: Package, prefix: pathlib.Path, out: pathlib.Path, gen: dict,
                stage: pathlib.Path) -> None:
    pkg = package.name

    def dep_libs(suffix: str) -> list[str]:
        return [f'-l{dep}__{suffix}' for dep in package.dependencies]

    def own(suffix: str) -> str:
        return f'-l{pkg}__{suffix}'

    lib = stage / 'lib'
    lib.mkdir(parents=True, exist_ok=True)
    inc = prefix / 'include'
    include_flags = [f'-I{out / d}' for d in ('c', 'typesupport_c', 'introspection_c',
                                               'fastrtps_c')]
    include_flags += [f'-I{p}' for p in sorted(inc.iterdir()) if p.is_dir()] + [f'-I{inc}']
    # The stage first: a venv that has an older build of this package installed must not
    # lend its libraries (without a newly added message) to the new one.
    common = ['-shared', '-fPIC', '-O2', '-w', *include_flags, f'-L{lib}', f'-L{prefix / "lib"}',
              '-Wl,-rpath,$ORIGIN']
    strict = ['-Wl,--no-undefined']  # the C libraries must resolve fully; Python ones resolve
    # their Python symbols against the interpreter at import time.
    runtime = ['-lrosidl_runtime_c', '-lrcutils']

    def build(name: str, srcs: list[str], libs: list[str], compiler: str = 'gcc',
              dest: pathlib.Path = lib) -> None:
        run([compiler, *common, *strict, *srcs, '-o', str(dest / name), *libs], package)

    generator_c = f'lib{pkg}__rosidl_generator_c.so'
    build(generator_c, sources(gen['c'], ('.c',)), [*dep_libs('rosidl_generator_c'), *runtime])
    build(f'lib{pkg}__rosidl_typesupport_introspection_c.so',
          sources(gen['introspection_c'], ('.c',)),
          [own('rosidl_generator_c'), *dep_libs('rosidl_typesupport_introspection_c'),
           *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_introspection_c', *runtime])
    build(f'lib{pkg}__rosidl_typesupport_fastrtps_c.so',
          sources(gen['fastrtps_c'], ('.cpp',)),
          [own('rosidl_generator_c'), *dep_libs('rosidl_typesupport_fastrtps_c'),
           *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_fastrtps_c',
           '-lrosidl_typesupport_fastrtps_cpp', '-lfastcdr', '-lrmw',
           '-lrosidl_dynamic_typesupport', *runtime], compiler='g++')
    build(f'lib{pkg}__rosidl_typesupport_c.so', sources(gen['typesupport_c'], ('.cpp',)),
          [own('rosidl_generator_c'), *dep_libs('rosidl_typesupport_c'),
           *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_c', *runtime], compiler='g++')

    py_inc = [f'-I{sysconfig.get_paths()["include"]}']
    import numpy
    py_inc.append(f'-I{numpy.get_include()}')
    py_out = out / 'py' / pkg
    support_c = [s for s in sources(gen['py'], ('.c',)) if '.ep.' not in s]
    generator_py = lib / f'lib{pkg}__rosidl_generator_py.so'
    run(['gcc', *common, *py_inc, *support_c, '-o', str(generator_py),
         own('rosidl_generator_c'), own('rosidl_typesupport_c'),
         *dep_libs('rosidl_generator_py'), *dep_libs('rosidl_generator_c'),
         *dep_libs('rosidl_typesupport_c'), *runtime, '-lrosidl_typesupport_c'], package)
    for ts in ('rosidl_typesupport_c', 'rosidl_typesupport_fastrtps_c',
               'rosidl_typesupport_introspection_c'):
        entry = py_out / f'_{pkg}_s.ep.{ts}.c'
        libs = [own('rosidl_generator_py'), own(ts), own('rosidl_typesupport_c'),
                own('rosidl_generator_c'), *dep_libs('rosidl_generator_py'), '-lrmw', *runtime]
        run(['gcc', *common, *py_inc, str(entry), '-o', str(py_out / f'{pkg}_s__{ts}.so'),
             '-Wl,-rpath,$ORIGIN/../../..', *libs], package)


def install(package: Package, prefix: pathlib.Path, out: pathlib.Path, gen: dict,
            stage: pathlib.Path, files: list[pathlib.Path]) -> None:
    pkg, source = package.name, package.source
    share = prefix / 'share' / pkg
    index = prefix / 'share' / 'ament_index' / 'resource_index'
    entries: list[str] = []
    for src in files:
        sub = src.parent.name
        (share / sub).mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, share / sub / src.name)
        entries.append(f'{sub}/{src.name}')
    for idl in gen['idl']:
        sub = idl.parent.name
        shutil.copy2(idl, share / sub / idl.name)
        entries.append(f'{sub}/{idl.name}')
    for json_file in (out / 'c' / pkg).rglob('*.json'):
        sub = json_file.parent.name
        shutil.copy2(json_file, share / sub / json_file.name)
    shutil.copy2(source / 'package.xml', share / 'package.xml')
    listing = '\n'.join(sorted(entries)) + '\n'
    for kind, content in (('packages', ''), ('rosidl_interfaces', listing)):
        (index / kind).mkdir(parents=True, exist_ok=True)
        (index / kind / pkg).write_text(content)
    for so in (stage / 'lib').glob('*.so'):
        shutil.copy2(so, prefix / 'lib' / so.name)
    site = pathlib.Path(sysconfig.get_paths()['purelib'])
    target = site / pkg
    if target.exists():
        shutil.rmtree(target)
    (out / 'py' / pkg / '__init__.py').touch()
    shutil.copytree(out / 'py' / pkg, target,
                    ignore=shutil.ignore_patterns('*.c', '*.h', '__pycache__'))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--prefix', type=pathlib.Path,
                        default=pathlib.Path(os.environ.get('VIRTUAL_ENV', sys.prefix)))
    parser.add_argument('--build-dir', type=pathlib.Path,
                        help='default: build/<package> next to this folder')
    parser.add_argument('--force', action='store_true', help='rebuild even if nothing changed')
    parser.add_argument('--source-dir', type=pathlib.Path, default=HERE,
                        help='folder with msg/, srv/, action/ and package.xml (default: here); '
                        'the package.xml names the package and its dependencies')
    parser.add_argument('--unless-installed', action='store_true',
                        help='do nothing when the package is installed already and not by this '
                        'script (a ROS install\'s control_msgs)')
    parser.add_argument('--generate-only', action='store_true',
                        help='run the generators and stop: no compiling, nothing installed')
    args = parser.parse_args(argv)
    prefix = args.prefix.resolve()
    source = args.source_dir.resolve()
    package = Package.from_source(source)
    pkg = package.name
    if args.unless_installed:
        where = installed_elsewhere(package, prefix)
        if where is not None:
            print(f'{pkg}: installed already ({where}); not building the venv copy')
            return 0
    files = interface_files(source)
    digest = source_digest(source, files)
    stamp = prefix / 'share' / pkg / package.stamp_name
    if not (args.force or args.generate_only) and stamp.exists() and \
            stamp.read_text() == digest:
        print(f'{pkg}: up to date')
        return 0
    out = (args.build_dir or HERE.parent / 'build' / pkg).resolve()
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    try:
        gen = generate(package, prefix, out, files)
    except Exception as error:  # the generators raise plain exceptions on malformed input
        sys.stderr.write(f'{pkg}: interface generation failed: {error}\n')
        return 1
    if args.generate_only:
        print(f'{pkg}: generated {len(files)} interfaces in {out}')
        return 0
    stage = out / 'stage'
    compile_all(package, prefix, out, gen, stage)
    install(package, prefix, out, gen, stage, files)
    stamp.write_text(digest)
    (prefix / 'share' / pkg / 'interfaces.json').write_text(
        json.dumps([str(f.relative_to(source)) for f in files], indent=1))
    print(f'{pkg}: generated and installed {len(files)} interfaces into {prefix}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
