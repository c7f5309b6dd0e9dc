"""Reads an upright MCAP log with the official `mcap` reader and `mcap-protobuf-support`'s
decoder (the message classes built from the FileDescriptorSet in the file, by `protobuf`), and
prints what it found as JSON on stdout:

    {"chunks": ["zstd", ...],
     "channels": {topic: {"message_encoding", "schema_name", "schema_encoding",
                          "fields": [[name, protobuf type name], ...],
                          "log_times": [...], "rows": [[value, ...], ...]}}}

Doubles are given as the unsigned 64-bit integer of their IEEE bits (so the Rust side compares
every bit, NaN payloads and -0.0 included); integers, bools and strings as themselves.
"""

import json
import struct
import sys

from google.protobuf.descriptor import FieldDescriptor
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

TYPE_NAMES = {
    FieldDescriptor.TYPE_DOUBLE: "double",
    FieldDescriptor.TYPE_UINT64: "uint64",
    FieldDescriptor.TYPE_BOOL: "bool",
    FieldDescriptor.TYPE_STRING: "string",
}


def value(field, v):
    if field.type == FieldDescriptor.TYPE_DOUBLE:
        return struct.unpack("<Q", struct.pack("<d", v))[0]
    return v


def main(path):
    out = {"chunks": [], "channels": {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        out["chunks"] = [c.compression for c in summary.chunk_indexes]
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            entry = out["channels"].get(channel.topic)
            if entry is None:
                fields = decoded.DESCRIPTOR.fields
                entry = out["channels"][channel.topic] = {
                    "message_encoding": channel.message_encoding,
                    "schema_name": schema.name,
                    "schema_encoding": schema.encoding,
                    "full_name": decoded.DESCRIPTOR.full_name,
                    "fields": [[f.name, TYPE_NAMES.get(f.type, str(f.type))] for f in fields],
                    "log_times": [],
                    "rows": [],
                }
            entry["log_times"].append(message.log_time)
            entry["rows"].append(
                [value(f, getattr(decoded, f.name)) for f in decoded.DESCRIPTOR.fields]
            )
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
