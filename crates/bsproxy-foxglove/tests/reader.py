"""Reads an MCAP recording with the `mcap` package for the bridge's tests: `reader.py FILE
[--cut]`. Prints one JSON report: the channels with their schemas, per topic the message count,
the first and last log time and whether log times increased. `--cut` reads a file a crash cut
short (no summary) with the stream reader, up to where it ends."""

import json
import sys

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message, Schema


def schema_data(record):
    """A JSON Schema as read; a protobuf descriptor (the 3D scene's) by its size."""
    return json.loads(record.data) if record.encoding == "jsonschema" else len(record.data)


def report(channels, schemas, messages, complete):
    counts, first, last, increasing = {}, {}, {}, {}
    for channel_id, log_time in messages:
        topic = channels[channel_id]["topic"]
        counts[topic] = counts.get(topic, 0) + 1
        first.setdefault(topic, log_time)
        increasing[topic] = increasing.get(topic, True) and log_time > last.get(topic, 0)
        last[topic] = log_time
    print(json.dumps({
        "channels": [
            {"topic": c["topic"], "encoding": c["encoding"], "schema": schemas.get(c["schema_id"])}
            for c in channels.values()
        ],
        "counts": counts, "first": first, "last": last, "increasing": increasing,
        "complete": complete,
    }))


def main():
    path = sys.argv[1]
    channels, schemas, messages = {}, {}, []
    if "--cut" in sys.argv:
        with open(path, "rb") as f:
            try:
                for record in StreamReader(f, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = {"name": record.name, "encoding": record.encoding,
                                              "data": schema_data(record)}
                    elif isinstance(record, Channel):
                        channels[record.id] = {"topic": record.topic, "encoding": record.message_encoding,
                                               "schema_id": record.schema_id}
                    elif isinstance(record, Message):
                        messages.append((record.channel_id, record.log_time))
            except Exception as e:  # the cut: whatever the reader says at the end
                print(f"cut: {type(e).__name__}: {e}", file=sys.stderr)
        report(channels, schemas, messages, complete=False)
        return
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        # In the order written, not sorted by log time: the times must increase as written.
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            schemas[schema.id] = {"name": schema.name, "encoding": schema.encoding,
                                  "data": schema_data(schema)}
            channels[channel.id] = {"topic": channel.topic, "encoding": channel.message_encoding,
                                    "schema_id": channel.schema_id}
            messages.append((channel.id, message.log_time))
        report(channels, schemas, messages, complete=summary is not None)


main()
