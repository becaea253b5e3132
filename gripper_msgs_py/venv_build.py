#!/usr/bin/env python3
"""Build and install the gripper_msgs interfaces into a Python virtual environment.

On a normal ROS 2 install, ``colcon build`` runs ``rosidl_generate_interfaces`` from
CMakeLists.txt. The ROS 2 wheels on the package index ship the same rosidl generators but
no colcon, so this script does the same job by hand:

1. translate the .msg/.srv/.action files to .idl and hash their type descriptions;
2. run the C, typesupport (C, introspection, Fast DDS) and Python generators;
3. compile the five shared libraries and three Python extension modules with gcc/g++,
   each linked against the matching libraries of its interface dependencies;
4. install them into the venv prefix in the layout ament and ros2cli expect.

Usage: ``python venv_build.py --prefix $VIRTUAL_ENV [--build-dir DIR]``. A malformed
interface file makes this script exit non-zero with the generator's error message.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig

PACKAGE = 'gripper_msgs'
HERE = pathlib.Path(__file__).resolve().parent
INTERFACE_DIRS = ('msg', 'srv', 'action')
# Interface packages gripper_msgs depends on (package.xml <depend>); service_msgs is needed by
# every .srv, action_msgs and unique_identifier_msgs by every .action.
DEPENDENCIES = (
    'builtin_interfaces', 'std_msgs', 'geometry_msgs',
    'service_msgs', 'action_msgs', 'unique_identifier_msgs',
)
STAMP_NAME = 'gripper_msgs.build-stamp'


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


def run(cmd: list[str]) -> None:
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        sys.stderr.write(' '.join(cmd) + '\n' + result.stdout + result.stderr)
        raise SystemExit(f'venv_build: compiling {PACKAGE} failed (command above)')


def generate(prefix: pathlib.Path, out: pathlib.Path, source: pathlib.Path,
             files: list[pathlib.Path]) -> dict:
    """Run the rosidl generators; return the lists of generated files per generator."""
    from rosidl_cli.command.translate.api import translate
    from rosidl_generator_c.cli import GenerateC
    from rosidl_generator_py.cli import GeneratePython
    from rosidl_typesupport_c.cli import GenerateCTypesupport
    from rosidl_typesupport_fastrtps_c.cli import GenerateFastRTPSCTypesupport
    from rosidl_typesupport_introspection_c.cli import GenerateIntrospectionCTypesupport

    share = prefix / 'share'
    include_paths = [str(share / dep) for dep in DEPENDENCIES]
    relative = [f'{source}:{f.relative_to(source)}' for f in files]
    idl_files = translate(
        package_name=PACKAGE, interface_files=relative, include_paths=include_paths,
        output_format='idl', output_path=out / 'idl')
    typesupports = ['rosidl_typesupport_fastrtps_c', 'rosidl_typesupport_introspection_c']
    generated = {
        'c': GenerateC('c').generate(PACKAGE, idl_files, include_paths, out / 'c' / PACKAGE),
        'typesupport_c': GenerateCTypesupport('ts_c', typesupport_implementations=typesupports)
        .generate(PACKAGE, idl_files, include_paths, out / 'typesupport_c' / PACKAGE),
        'introspection_c': GenerateIntrospectionCTypesupport('intro').generate(
            PACKAGE, idl_files, include_paths, out / 'introspection_c' / PACKAGE),
        'fastrtps_c': GenerateFastRTPSCTypesupport('fastrtps').generate(
            PACKAGE, idl_files, include_paths, out / 'fastrtps_c' / PACKAGE),
        'py': GeneratePython('py', typesupport_implementations=[
            'rosidl_typesupport_c', *typesupports]).generate(
            PACKAGE, idl_files, include_paths, out / 'py' / PACKAGE),
    }
    generated['idl'] = [pathlib.Path(p.split(':', 1)[0]) / p.split(':', 1)[1] for p in idl_files]
    return generated


def sources(files, suffixes) -> list[str]:
    return sorted(str(f) for f in files if str(f).endswith(suffixes))


def dep_libs(suffix: str) -> list[str]:
    return [f'-l{dep}__{suffix}' for dep in DEPENDENCIES]


def own(suffix: str) -> str:
    return f'-l{PACKAGE}__{suffix}'


def compile_all(prefix: pathlib.Path, out: pathlib.Path, gen: dict, stage: pathlib.Path) -> None:
    lib = stage / 'lib'
    lib.mkdir(parents=True, exist_ok=True)
    inc = prefix / 'include'
    include_flags = [f'-I{out / d}' for d in ('c', 'typesupport_c', 'introspection_c',
                                               'fastrtps_c')]
    include_flags += [f'-I{p}' for p in sorted(inc.iterdir()) if p.is_dir()] + [f'-I{inc}']
    common = ['-shared', '-fPIC', '-O2', '-w', *include_flags, f'-L{prefix / "lib"}', f'-L{lib}',
              '-Wl,-rpath,$ORIGIN']
    strict = ['-Wl,--no-undefined']  # the C libraries must resolve fully; Python ones resolve
    # their Python symbols against the interpreter at import time.
    runtime = ['-lrosidl_runtime_c', '-lrcutils']

    def build(name: str, srcs: list[str], libs: list[str], compiler: str = 'gcc',
              dest: pathlib.Path = lib) -> None:
        run([compiler, *common, *strict, *srcs, '-o', str(dest / name), *libs])

    generator_c = f'lib{PACKAGE}__rosidl_generator_c.so'
    build(generator_c, sources(gen['c'], ('.c',)), [*dep_libs('rosidl_generator_c'), *runtime])
    build(f'lib{PACKAGE}__rosidl_typesupport_introspection_c.so',
          sources(gen['introspection_c'], ('.c',)),
          [own('rosidl_generator_c'), *dep_libs('rosidl_typesupport_introspection_c'),
           *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_introspection_c', *runtime])
    build(f'lib{PACKAGE}__rosidl_typesupport_fastrtps_c.so',
          sources(gen['fastrtps_c'], ('.cpp',)),
          [own('rosidl_generator_c'), *dep_libs('rosidl_typesupport_fastrtps_c'),
           *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_fastrtps_c',
           '-lrosidl_typesupport_fastrtps_cpp', '-lfastcdr', '-lrmw',
           '-lrosidl_dynamic_typesupport', *runtime], compiler='g++')
    build(f'lib{PACKAGE}__rosidl_typesupport_c.so', sources(gen['typesupport_c'], ('.cpp',)),
          [own('rosidl_generator_c'), *dep_libs('rosidl_typesupport_c'),
           *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_c', *runtime], compiler='g++')

    py_inc = [f'-I{sysconfig.get_paths()["include"]}']
    import numpy
    py_inc.append(f'-I{numpy.get_include()}')
    py_out = out / 'py' / PACKAGE
    support_c = [s for s in sources(gen['py'], ('.c',)) if '.ep.' not in s]
    generator_py = lib / f'lib{PACKAGE}__rosidl_generator_py.so'
    run(['gcc', *common, *py_inc, *support_c, '-o', str(generator_py),
         own('rosidl_generator_c'), own('rosidl_typesupport_c'),
         *dep_libs('rosidl_generator_py'), *dep_libs('rosidl_generator_c'),
         *dep_libs('rosidl_typesupport_c'), *runtime, '-lrosidl_typesupport_c'])
    for ts in ('rosidl_typesupport_c', 'rosidl_typesupport_fastrtps_c',
               'rosidl_typesupport_introspection_c'):
        entry = py_out / f'_{PACKAGE}_s.ep.{ts}.c'
        libs = [own('rosidl_generator_py'), own(ts), own('rosidl_typesupport_c'),
                own('rosidl_generator_c'), *dep_libs('rosidl_generator_py'), '-lrmw', *runtime]
        run(['gcc', *common, *py_inc, str(entry), '-o', str(py_out / f'{PACKAGE}_s__{ts}.so'),
             '-Wl,-rpath,$ORIGIN/../../..', *libs])


def install(prefix: pathlib.Path, out: pathlib.Path, gen: dict, stage: pathlib.Path,
            source: pathlib.Path, files: list[pathlib.Path]) -> None:
    share = prefix / 'share' / PACKAGE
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
    for json_file in (out / 'c' / PACKAGE).rglob('*.json'):
        sub = json_file.parent.name
        shutil.copy2(json_file, share / sub / json_file.name)
    shutil.copy2(source / 'package.xml', share / 'package.xml')
    listing = '\n'.join(sorted(entries)) + '\n'
    for kind, content in (('packages', ''), ('rosidl_interfaces', listing)):
        (index / kind).mkdir(parents=True, exist_ok=True)
        (index / kind / PACKAGE).write_text(content)
    for so in (stage / 'lib').glob('*.so'):
        shutil.copy2(so, prefix / 'lib' / so.name)
    site = pathlib.Path(sysconfig.get_paths()['purelib'])
    target = site / PACKAGE
    if target.exists():
        shutil.rmtree(target)
    (out / 'py' / PACKAGE / '__init__.py').touch()
    shutil.copytree(out / 'py' / PACKAGE, target,
                    ignore=shutil.ignore_patterns('*.c', '*.h', '__pycache__'))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--prefix', type=pathlib.Path,
                        default=pathlib.Path(os.environ.get('VIRTUAL_ENV', sys.prefix)))
    parser.add_argument('--build-dir', type=pathlib.Path, default=HERE.parent / 'build' / PACKAGE)
    parser.add_argument('--force', action='store_true', help='rebuild even if nothing changed')
    parser.add_argument('--source-dir', type=pathlib.Path, default=HERE,
                        help='folder with msg/, srv/, action/ and package.xml (default: here)')
    parser.add_argument('--generate-only', action='store_true',
                        help='run the generators and stop: no compiling, nothing installed')
    args = parser.parse_args(argv)
    prefix = args.prefix.resolve()
    source = args.source_dir.resolve()
    files = interface_files(source)
    digest = source_digest(source, files)
    stamp = prefix / 'share' / PACKAGE / STAMP_NAME
    if not (args.force or args.generate_only) and stamp.exists() and \
            stamp.read_text() == digest:
        print(f'{PACKAGE}: up to date')
        return 0
    out = args.build_dir.resolve()
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    try:
        gen = generate(prefix, out, source, files)
    except Exception as error:  # the generators raise plain exceptions on malformed input
        sys.stderr.write(f'{PACKAGE}: interface generation failed: {error}\n')
        return 1
    if args.generate_only:
        print(f'{PACKAGE}: generated {len(files)} interfaces in {out}')
        return 0
    stage = out / 'stage'
    compile_all(prefix, out, gen, stage)
    install(prefix, out, gen, stage, source, files)
    stamp.write_text(digest)
    (prefix / 'share' / PACKAGE / 'interfaces.json').write_text(
        json.dumps([str(f.relative_to(source)) for f in files], indent=1))
    print(f'{PACKAGE}: generated and installed {len(files)} interfaces into {prefix}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
