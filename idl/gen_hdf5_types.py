#!/usr/bin/python3
"""Generates the HDF5 compound types of every message in exo.idl (one definition of a message).

Usage (the build runs it): gen_hdf5_types.py IDL OUT_HPP OUT_CPP

The recorder stores each topic as a table whose rows are idlc's C structs (`exo_<Name>` in
"exo.h"). Rather than describe every struct a second time by hand, this script reads the IDL and
emits C++ that builds each H5T compound with HOFFSET (offsetof) on idlc's struct, so the layout
is the compiler's, never a guess; a unit test checks sizes and offsets against idlc's descriptors.

It understands the subset of IDL that exo.idl uses, and refuses anything else with file:line:
  module (nested), const (integer, for array bounds), @final / @key / @topic annotations,
  struct with members of primitive types, fixed arrays (`float raw_mv[4]`, `x[kConst][2]`) and
  bounded strings (`string<15>`, stored as fixed-length strings of 16 bytes like idlc's char[16]).
Sequences, unbounded strings, unions, enums, typedefs and nested structs are refused: the stack's
messages are fixed-size by design (exo.idl's header), and a recorder row must be fixed-size too.
"""
import re
import sys

# IDL primitive -> (HDF5 native type expression, C type idlc uses). `boolean` gets its own enum.
PRIMITIVES = {
    "unsigned long long": "H5T_NATIVE_UINT64",
    "long long": "H5T_NATIVE_INT64",
    "unsigned long": "H5T_NATIVE_UINT32",
    "long": "H5T_NATIVE_INT32",
    "unsigned short": "H5T_NATIVE_UINT16",
    "short": "H5T_NATIVE_INT16",
    "octet": "H5T_NATIVE_UINT8",
    "uint8": "H5T_NATIVE_UINT8",
    "int8": "H5T_NATIVE_INT8",
    "uint16": "H5T_NATIVE_UINT16",
    "int16": "H5T_NATIVE_INT16",
    "uint32": "H5T_NATIVE_UINT32",
    "int32": "H5T_NATIVE_INT32",
    "uint64": "H5T_NATIVE_UINT64",
    "int64": "H5T_NATIVE_INT64",
    "char": "H5T_NATIVE_CHAR",
    "float": "H5T_NATIVE_FLOAT",
    "double": "H5T_NATIVE_DOUBLE",
    "boolean": None,
}
ANNOTATIONS = {"final", "key", "topic", "appendable", "nested"}  # @appendable is refused below


class IdlError(Exception):
    pass


def tokenize(text, path):
    """Tokens with their line numbers; comments and preprocessor lines dropped."""
    tokens = []
    spec = re.compile(r"""
        (?P<ws>[ \t\r]+) | (?P<nl>\n) | (?P<lc>//[^\n]*) | (?P<bc>/\*.*?\*/) | (?P<pp>\#[^\n]*)
      | (?P<str>"[^"\n]*") | (?P<num>0[xX][0-9a-fA-F]+|\d+) | (?P<id>[A-Za-z_][A-Za-z_0-9]*)
      | (?P<sym>::|[{}();:,<>\[\]=@-])
    """, re.S | re.X)
    line, pos = 1, 0
    while pos < len(text):
        m = spec.match(text, pos)
        if not m:
            raise IdlError(f"{path}:{line}: unexpected character {text[pos]!r}")
        kind = m.lastgroup
        value = m.group()
        if kind in ("str", "num", "id", "sym"):
            tokens.append((kind, value, line))
        line += value.count("\n")
        pos = m.end()
    tokens.append(("eof", "", line))
    return tokens


class Parser:
    def __init__(self, tokens, path):
        self.t = tokens
        self.i = 0
        self.path = path
        self.consts = {}     # scoped name and plain name -> int
        self.structs = []    # dicts: scoped, c_name, members, line

    def peek(self, k=0):
        return self.t[self.i + k]

    def err(self, what, tok=None):
        tok = tok or self.peek()
        return IdlError(f"{self.path}:{tok[2]}: {what}")

    def take(self, value=None, kind=None):
        tok = self.peek()
        if (value is not None and tok[1] != value) or (kind is not None and tok[0] != kind):
            want = repr(value) if value is not None else kind
            raise self.err(f"expected {want}, found {tok[1]!r}" if tok[0] != "eof" else f"expected {want}, found end of file")
        self.i += 1
        return tok

    def annotations(self):
        names = []
        while self.peek()[1] == "@":
            self.take("@")
            tok = self.take(kind="id")
            if tok[1] not in ANNOTATIONS or tok[1] == "appendable":
                raise self.err(f"annotation @{tok[1]} is not supported (messages are @final)", tok)
            if self.peek()[1] == "(":  # e.g. @topic(platform="...")
                depth = 0
                while True:
                    v = self.take()[1]
                    depth += v == "("
                    depth -= v == ")"
                    if depth == 0:
                        break
            names.append(tok[1])
        return names

    def parse(self):
        self.definitions([])
        self.take(kind="eof")
        if not self.structs:
            raise IdlError(f"{self.path}: no struct found")
        return self.structs

    def definitions(self, scope):
        while self.peek()[0] != "eof" and self.peek()[1] != "}":
            notes = self.annotations()
            tok = self.peek()
            if tok[1] == "module":
                self.take("module")
                name = self.take(kind="id")[1]
                self.take("{")
                self.definitions(scope + [name])
                self.take("}")
                self.take(";")
            elif tok[1] == "const":
                self.const(scope)
            elif tok[1] == "struct":
                self.struct(scope, notes, tok)
            else:
                raise self.err(f"'{tok[1]}' is not supported here (module, const and struct only)")

    def type_name(self):
        """A primitive type name (possibly several words) or string<N>; returns (kind, value)."""
        tok = self.peek()
        if tok[1] == "string":
            self.take("string")
            if self.peek()[1] != "<":
                raise self.err("unbounded string: use string<N> (messages are fixed-size)")
            self.take("<")
            bound = self.int_expr()
            self.take(">")
            if bound < 1:
                raise self.err("string bound must be at least 1")
            return ("string", bound)
        if tok[1] in ("sequence", "wstring", "any", "union", "enum", "map", "wchar", "long double"):
            raise self.err(f"'{tok[1]}' is not supported (messages are fixed-size structs of primitives)")
        words = []
        if tok[1] == "unsigned":
            words.append(self.take()[1])
        first = self.take(kind="id")
        words.append(first[1])
        if first[1] == "long" and self.peek()[1] == "long":
            words.append(self.take()[1])
        if first[1] == "long" and self.peek()[1] == "double":
            raise self.err("long double is not supported")
        name = " ".join(words)
        if name not in PRIMITIVES:
            raise self.err(f"type '{name}' is not supported (primitive types, arrays and string<N> only)", first)
        return ("primitive", name)

    def int_expr(self):
        tok = self.peek()
        neg = False
        if tok[1] == "-":
            self.take("-")
            neg = True
            tok = self.peek()
        if tok[0] == "num":
            self.take()
            v = int(tok[1], 0)
        elif tok[0] == "id":
            name = self.scoped_name()
            if name not in self.consts:
                raise self.err(f"unknown constant '{name}'", tok)
            v = self.consts[name]
        else:
            raise self.err(f"expected an integer, found {tok[1]!r}")
        return -v if neg else v

    def scoped_name(self):
        parts = [self.take(kind="id")[1]]
        while self.peek()[1] == "::":
            self.take("::")
            parts.append(self.take(kind="id")[1])
        return "::".join(parts)

    def const(self, scope):
        self.take("const")
        kind, ctype = self.type_name()
        name = self.take(kind="id")[1]
        self.take("=")
        if kind == "primitive" and ctype not in ("float", "double", "boolean", "char"):
            value = self.int_expr()
            self.consts[name] = value
            self.consts["::".join(scope + [name])] = value
        else:  # non-integer constants cannot bound an array: skip their value
            while self.peek()[1] != ";":
                self.take()
        self.take(";")

    def struct(self, scope, notes, tok):
        self.take("struct")
        name = self.take(kind="id")[1]
        if "final" not in notes:
            raise self.err(f"struct {name} must be @final (plain CDR, fixed layout)", tok)
        if self.peek()[1] == ":":
            raise self.err(f"struct {name}: inheritance is not supported")
        self.take("{")
        members = []
        seen = set()
        while self.peek()[1] != "}":
            mnotes = self.annotations()
            mtok = self.peek()
            kind, value = self.type_name()
            while True:
                ntok = self.take(kind="id")
                dims = []
                while self.peek()[1] == "[":
                    self.take("[")
                    d = self.int_expr()
                    if d < 1:
                        raise self.err(f"array {ntok[1]}: dimension must be at least 1", ntok)
                    dims.append(d)
                    self.take("]")
                if len(dims) > 8:
                    raise self.err(f"array {ntok[1]}: at most 8 dimensions", ntok)
                if ntok[1] in seen:
                    raise self.err(f"struct {name}: member '{ntok[1]}' declared twice", ntok)
                if ntok[1] == "received_ns":
                    raise self.err(f"struct {name}: 'received_ns' is the recorder's own column", ntok)
                seen.add(ntok[1])
                members.append({"name": ntok[1], "kind": kind, "type": value, "dims": dims,
                                "key": "key" in mnotes, "line": mtok[2]})
                if self.peek()[1] == ",":
                    self.take(",")
                    continue
                break
            self.take(";")
        self.take("}")
        self.take(";")
        if not members:
            raise self.err(f"struct {name} has no members", tok)
        self.structs.append({"scoped": "::".join(scope + [name]), "c_name": "_".join(scope + [name]),
                             "name": name, "members": members, "line": tok[2]})


def h5_expr(m):
    """C++ expression giving a new (owned) HDF5 type id for member m."""
    if m["kind"] == "string":
        base = f"bounded_string({m['type'] + 1})"  # idlc: string<N> -> char[N + 1], NUL-terminated
    elif m["type"] == "boolean":
        base = "boolean_type()"
    else:
        base = f"H5Tcopy({PRIMITIVES[m['type']]})"
    if not m["dims"]:
        return base
    dims = ", ".join(f"{d}" for d in m["dims"])
    return f"array_of({base}, {{{dims}}})"


def idl_type_text(m):
    t = f"string<{m['type']}>" if m["kind"] == "string" else m["type"]
    return t + "".join(f"[{d}]" for d in m["dims"])


def generate(structs, idl_name):
    hpp = f"""// Generated by idl/gen_hdf5_types.py from {idl_name}. Do not edit: change the IDL.
//
// The HDF5 compound type of every message, built with HOFFSET on idlc's C struct (exo.h), and a
// lookup by the type name the QoS profile uses ("exo::JointState").
#pragma once

#include <hdf5.h>

#include <cstddef>
#include <string_view>

#include "dds/dds.h"

namespace exo::hdf5_types {{

struct Member {{
  const char* name;      // as in the IDL
  const char* idl_type;  // e.g. "float[4]", "string<15>"
  size_t offset;         // offsetof in the C struct
  size_t size;           // sizeof the C member
  bool key;              // @key
}};

struct TypeInfo {{
  const char* type_name;  // scoped IDL name, e.g. "exo::JointState" (as in deploy/qos.yaml)
  const char* c_name;     // idlc's struct, e.g. "exo_JointState"
  size_t size;            // sizeof the C struct
  hid_t (*build)();       // a new H5T compound (the caller closes it); H5I_INVALID_HID on failure
  const Member* members;
  size_t member_count;
  const dds_topic_descriptor_t* descriptor;  // idlc's, to cross-check the layout in tests
}};

// Every struct of the IDL, in declaration order.
extern const TypeInfo kTypes[];
extern const size_t kTypeCount;

// nullptr if the IDL has no struct of that name.
const TypeInfo* find(std::string_view type_name) noexcept;

}}  // namespace exo::hdf5_types

// X(c_type, "scoped::Name") for every struct: lets C++ code instantiate a template per message
// type from the one list the IDL gives.
#define EXO_HDF5_FOR_EACH_TYPE(X) \\
"""
    hpp += "".join(f"  X({s['c_name']}, \"{s['scoped']}\") \\\n" for s in structs)
    hpp += "\n"

    cpp = f"""// Generated by idl/gen_hdf5_types.py from {idl_name}. Do not edit: change the IDL.
#include "exo_hdf5_types.hpp"

#include <initializer_list>

#include "exo.h"

namespace exo::hdf5_types {{
namespace {{

// Each helper takes ownership of the type ids passed in and returns a new one (or
// H5I_INVALID_HID, which every later helper passes on), so a builder is a flat list of inserts.
hid_t bounded_string(size_t bytes) {{
  const hid_t t = H5Tcopy(H5T_C_S1);
  if (t < 0) return H5I_INVALID_HID;
  if (H5Tset_size(t, bytes) < 0 || H5Tset_strpad(t, H5T_STR_NULLTERM) < 0) {{
    H5Tclose(t);
    return H5I_INVALID_HID;
  }}
  return t;
}}

// IDL boolean (C bool, one byte) as the enum h5py reads as numpy bool: FALSE = 0, TRUE = 1.
hid_t boolean_type() {{
  const hid_t t = H5Tenum_create(H5T_NATIVE_INT8);
  if (t < 0) return H5I_INVALID_HID;
  const signed char no = 0, yes = 1;
  if (H5Tenum_insert(t, "FALSE", &no) < 0 || H5Tenum_insert(t, "TRUE", &yes) < 0) {{
    H5Tclose(t);
    return H5I_INVALID_HID;
  }}
  return t;
}}

hid_t array_of(hid_t base, std::initializer_list<hsize_t> dims) {{
  if (base < 0) return H5I_INVALID_HID;
  hsize_t d[8] = {{}};
  unsigned n = 0;
  for (const hsize_t x : dims) d[n++] = x;
  const hid_t t = H5Tarray_create2(base, n, d);
  H5Tclose(base);
  return t;
}}

// Inserts `member` (owned) into `compound`; on any failure closes both and returns false.
bool insert(hid_t compound, const char* name, size_t offset, hid_t member) {{
  const bool ok = member >= 0 && H5Tinsert(compound, name, offset, member) >= 0;
  if (member >= 0) H5Tclose(member);
  if (!ok) H5Tclose(compound);
  return ok;
}}

"""
    for s in structs:
        c = s["c_name"]
        cpp += f"// {s['scoped']} ({idl_name}:{s['line']})\n"
        cpp += f"hid_t build_{c}() {{\n"
        cpp += f"  const hid_t t = H5Tcreate(H5T_COMPOUND, sizeof({c}));\n"
        cpp += "  if (t < 0) return H5I_INVALID_HID;\n"
        for m in s["members"]:
            cpp += (f"  if (!insert(t, \"{m['name']}\", HOFFSET({c}, {m['name']}), {h5_expr(m)}))"
                    " return H5I_INVALID_HID;\n")
        cpp += "  return t;\n}\n\n"
        cpp += f"const Member members_{c}[] = {{\n"
        for m in s["members"]:
            cpp += (f"    {{\"{m['name']}\", \"{idl_type_text(m)}\", offsetof({c}, {m['name']}), "
                    f"sizeof({c}::{m['name']}), {'true' if m['key'] else 'false'}}},\n")
        cpp += "};\n\n"
    cpp += "}  // namespace\n\nconst TypeInfo kTypes[] = {\n"
    for s in structs:
        c = s["c_name"]
        cpp += (f"    {{\"{s['scoped']}\", \"{c}\", sizeof({c}), &build_{c}, members_{c}, "
                f"{len(s['members'])}, &{c}_desc}},\n")
    cpp += "};\n"
    cpp += f"const size_t kTypeCount = {len(structs)};\n\n"
    cpp += """const TypeInfo* find(std::string_view type_name) noexcept {
  for (size_t i = 0; i < kTypeCount; ++i)
    if (type_name == kTypes[i].type_name) return &kTypes[i];
  return nullptr;
}

}  // namespace exo::hdf5_types
"""
    return hpp, cpp


def write_if_changed(path, text):
    """Leaves an unchanged output untouched, so its dependents are not rebuilt."""
    try:
        with open(path) as f:
            if f.read() == text:
                return
    except OSError:
        pass
    with open(path, "w") as f:
        f.write(text)


def main(argv):
    if len(argv) != 4:
        print("usage: gen_hdf5_types.py IDL OUT_HPP OUT_CPP", file=sys.stderr)
        return 2
    idl, out_hpp, out_cpp = argv[1:]
    try:
        with open(idl) as f:
            text = f.read()
        structs = Parser(tokenize(text, idl), idl).parse()
    except (OSError, IdlError) as e:
        print(f"gen_hdf5_types: {e}", file=sys.stderr)
        return 1
    hpp, cpp = generate(structs, idl.rsplit("/", 1)[-1])
    write_if_changed(out_hpp, hpp)
    write_if_changed(out_cpp, cpp)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
