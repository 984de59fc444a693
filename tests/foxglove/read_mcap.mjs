// Read a recording the way Foxglove opens a local MCAP file, and print what it found as one JSON line.
//
// Foxglove reads a file through @mcap/core's indexed reader when the file has a summary with chunk indexes and
// channels, and otherwise streams it from the start with @mcap/core's stream reader (a file whose writer was
// killed has no summary). Compressed chunks go through @foxglove/wasm-zstd. Every chunk's CRC is checked.
//
//   node read_mcap.mjs FILE
//   -> {"reader": "indexed"|"stream", "channels": {topic: {messageEncoding, schemaName, schemaEncoding, schema}},
//       "counts": {topic: messages}, "messages": {topic: [first, last] decoded as JSON}, "metadata": [names]}
import { open } from "node:fs/promises";

import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import zstd from "@foxglove/wasm-zstd";

await zstd.isLoaded;
const decompressHandlers = { zstd: (buffer, size) => zstd.decompress(buffer, Number(size)) };
const decoder = new TextDecoder();
const file = await open(process.argv[2]);

const readable = {
  size: async () => BigInt((await file.stat()).size),
  read: async (offset, size) => {
    const buffer = new Uint8Array(Number(size));
    await file.read(buffer, 0, buffer.length, Number(offset));
    return buffer;
  },
};

async function indexedReader() {
  try {
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    return reader.chunkIndexes.length > 0 && reader.channelsById.size > 0 ? reader : undefined;
  } catch {
    return undefined; // no summary, or a broken one: Foxglove streams the file instead
  }
}

const channels = new Map(); // id -> channel record
const schemas = new Map(); // id -> schema record
const counts = {};
const messages = {};
const metadata = [];

function onMessage(message) {
  const topic = channels.get(message.channelId).topic;
  const value = JSON.parse(decoder.decode(message.data));
  counts[topic] = (counts[topic] ?? 0) + 1;
  messages[topic] = messages[topic] === undefined ? [value, value] : [messages[topic][0], value];
}

let kind;
const reader = await indexedReader();
if (reader !== undefined) {
  kind = "indexed";
  for (const [id, channel] of reader.channelsById) channels.set(id, channel);
  for (const [id, schema] of reader.schemasById) schemas.set(id, schema);
  for await (const message of reader.readMessages({ validateCrcs: true })) onMessage(message);
  for await (const record of reader.readMetadata()) metadata.push(record.name);
} else {
  kind = "stream";
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  const { size } = await file.stat();
  const block = new Uint8Array(1 << 20);
  for (let offset = 0; offset < size; offset += block.length) {
    const { bytesRead } = await file.read(block, 0, block.length, offset);
    stream.append(block.subarray(0, bytesRead));
    for (let record; (record = stream.nextRecord()); ) {
      if (record.type === "Schema") schemas.set(record.id, record);
      else if (record.type === "Channel") channels.set(record.id, record);
      else if (record.type === "Message") onMessage(record);
      else if (record.type === "Metadata") metadata.push(record.name);
    }
  }
}
await file.close();

const described = {};
for (const channel of channels.values()) {
  const schema = schemas.get(channel.schemaId);
  described[channel.topic] = {
    messageEncoding: channel.messageEncoding,
    schemaName: schema?.name,
    schemaEncoding: schema?.encoding,
    schema: schema === undefined ? undefined : JSON.parse(decoder.decode(schema.data)),
  };
}
console.log(JSON.stringify({ reader: kind, channels: described, counts, messages, metadata }));
