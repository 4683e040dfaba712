// Read a bag as Foxglove does: @mcap/core's indexed reader with @mcap/support's decompress handlers,
// each channel's ros2msg schema parsed by @foxglove/rosmsg and its CDR messages decoded by
// @foxglove/rosmsg2-serialization. Prints one JSON object: per topic its type and count, and the
// decoded messages of the topics given after the file (all of them, or at most --limit each).
// Every message of the bag is decoded, unless --only: then only those of the topics given are read.
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const [file, ...args] = process.argv.slice(2);
const only = args.includes("--only");
const rest = args.filter((a) => a !== "--only");
const limitAt = rest.indexOf("--limit");
const limit = limitAt >= 0 ? Number(rest[limitAt + 1]) : Infinity;
const wanted = new Set(limitAt >= 0 ? rest.slice(0, limitAt) : rest);

const handle = await open(file, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, size) => {
    const buffer = new Uint8Array(Number(size));
    await handle.read(buffer, 0, Number(size), Number(offset));
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });
const readers = new Map();
const topics = {};
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
    throw new Error(`${channel.topic}: schema ${schema.encoding}, messages ${channel.messageEncoding}`);
  }
  const text = new TextDecoder().decode(schema.data);
  readers.set(id, new MessageReader(parse(text, { ros2: true })));
  topics[channel.topic] = { type: schema.name, count: 0 };
}
const messages = {};
const toJson = (_key, value) => (typeof value === "bigint" ? Number(value)
  : ArrayBuffer.isView(value) ? Array.from(value) : value);
for await (const m of reader.readMessages(only ? { topics: [...wanted] } : {})) {
  const channel = reader.channelsById.get(m.channelId);
  const entry = topics[channel.topic];
  const decoded = readers.get(m.channelId).readMessage(m.data);  // every message is decoded
  entry.count += 1;
  if (wanted.has(channel.topic) && entry.count <= limit) {
    (messages[channel.topic] ??= []).push({ logTime: Number(m.logTime), message: decoded });
  }
}
await handle.close();
const compression = [...new Set([...reader.chunkIndexes].map((c) => c.compression))];
process.stdout.write(JSON.stringify({ profile: reader.header.profile, compression, topics, messages }, toJson));
