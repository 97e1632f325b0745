"""The Python structures against the C header and the Rust layout they are generated from."""

import ctypes
import re
import subprocess

from conftest import REPO

from dfav import wire
from dfav.layout import layout_lines


def test_every_structure_has_the_rust_size_alignment_and_offsets():
    for name, (size, align, fields) in wire.RUST_LAYOUT.items():
        cls = getattr(wire, name)
        assert (ctypes.sizeof(cls), ctypes.alignment(cls)) == (size, align), name
        assert [(f, getattr(cls, f).offset, getattr(cls, f).size) for f, _ in cls._fields_] == [
            tuple(f) for f in fields
        ], name


def test_the_c_compiler_sees_the_same_layout_in_include_dfav_h(tmp_path):
    lines = []
    for name, (_, _, fields) in wire.RUST_LAYOUT.items():
        c = f"Dfav{name}"
        lines.append(f'printf("{c} %zu %zu\\n", sizeof({c}), _Alignof({c}));')
        for field, _, _ in fields:
            lines.append(
                f'printf("{c}.{field} %zu %zu\\n", offsetof({c}, {field}), sizeof((({c} *)0)->{field}));'
            )
    src = tmp_path / "layout.c"
    src.write_text(
        '#include <stddef.h>\n#include <stdio.h>\n#include "dfav.h"\nint main(void) {\n'
        + "\n".join(lines)
        + "\nreturn 0;\n}\n"
    )
    exe = tmp_path / "layout"
    subprocess.run(["cc", "-std=c11", "-I", str(REPO / "include"), str(src), "-o", str(exe)], check=True)
    c_lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    assert c_lines == layout_lines()


def test_the_protocol_version_and_flags_are_the_headers():
    header = (REPO / "include" / "dfav.h").read_text()
    version = re.search(r"#define DFAV_PROTOCOL_VERSION (\d+)u", header)
    assert version and int(version.group(1)) == wire.PROTOCOL_VERSION
    for macro, value in re.findall(r"#define DFAV_(STATE_FLAG_\w+) (0x[0-9a-fA-F]+|\d+)u?", header):
        assert getattr(wire, macro) == int(value, 0), macro
