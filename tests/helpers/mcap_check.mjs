// Reads an MCAP file with the reference reader, @mcap/core (Foxglove's), as a second opinion on
// fb-record's writer: the streaming reader (magic at both ends, every record, every chunk's CRC)
// and the indexed reader (footer, summary CRC, statistics, chunk and message indexes). Prints
// JSON: counts per topic from each, the schemas and encodings per topic, the statistics, and
// writes the first message of IMAGE_TOPIC's decoded image bytes to OUT_IMAGE; the first 50
// messages of the log channel (fb/log, foxglove.Log) decoded, as logs.
//   node mcap_check.mjs FILE [IMAGE_TOPIC OUT_IMAGE]
// Exit 1 with the reader's error on stderr if either reader refuses the file.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { open, readFile, writeFile } from "node:fs/promises";

const [file, imageTopic, outImage] = process.argv.slice(2);
const decompressHandlers = await loadDecompressHandlers();

function streamRead(bytes) {
  const reader = new McapStreamReader({ includeChunks: true, decompressHandlers, validateCrcs: true });
  reader.append(bytes);
  const out = { counts: {}, chunks: 0, header: null, footer: false, dataEnd: false };
  const topics = new Map();
  for (let r; (r = reader.nextRecord()); ) {
    if (r.type === "Header") out.header = { profile: r.profile, library: r.library };
    else if (r.type === "Channel") topics.set(r.id, r.topic);
    else if (r.type === "Chunk") out.chunks++;
    else if (r.type === "DataEnd") out.dataEnd = true;
    else if (r.type === "Footer") out.footer = true;
    else if (r.type === "Message") {
      const t = topics.get(r.channelId);
      out.counts[t] = (out.counts[t] ?? 0) + 1;
    }
  }
  if (!reader.done()) throw new Error("the stream reader did not reach the end magic");
  return out;
}

async function indexedRead() {
  const fh = await open(file, "r");
  const readable = {
    size: async () => BigInt((await fh.stat()).size),
    read: async (offset, size) => {
      const buf = Buffer.alloc(Number(size));
      await fh.read(buf, 0, Number(size), Number(offset));
      return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
    },
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const out = { counts: {}, schemas: {}, statistics: null, chunkIndexes: reader.chunkIndexes.length };
  for (const ch of reader.channelsById.values()) {
    const s = reader.schemasById.get(ch.schemaId);
    out.schemas[ch.topic] = { schema: s?.name, schemaEncoding: s?.encoding, messageEncoding: ch.messageEncoding };
  }
  const st = reader.statistics;
  if (st) {
    const perTopic = {};
    for (const [id, n] of st.channelMessageCounts) perTopic[reader.channelsById.get(id).topic] = Number(n);
    out.statistics = { messageCount: Number(st.messageCount), chunkCount: st.chunkCount, perTopic };
  }
  let image = null;
  out.logs = [];
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const t = reader.channelsById.get(m.channelId).topic;
    out.counts[t] = (out.counts[t] ?? 0) + 1;
    if (t === "fb/log" && out.logs.length < 50) out.logs.push(JSON.parse(new TextDecoder().decode(m.data)));
    if (t === imageTopic && !image) {
      const j = JSON.parse(new TextDecoder().decode(m.data));
      image = { format: j.format ?? j.encoding, width: j.width, height: j.height, bytes: 0 };
      const data = Buffer.from(j.data, "base64");
      image.bytes = data.length;
      if (outImage) await writeFile(outImage, data);
    }
  }
  out.image = image;
  await fh.close();
  return out;
}

try {
  const stream = streamRead(await readFile(file));
  const indexed = await indexedRead();
  console.log(JSON.stringify({ stream, indexed }));
} catch (e) {
  console.error(`mcap_check: ${file}: ${e.message}`);
  process.exit(1);
}
