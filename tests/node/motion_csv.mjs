// The motion CSV `intomo fit --csv` writes (time_s,audio_time_s,x,y,z,...; the
// reach checks' reference clips write time_s,x,y,z), read the one way the
// tests read it.
//
//   readMotionCsv(text, file) -> { columns, rows }
//     columns: the header's names; rows: one object a data row, every column
//     by name, and t (time_s) and p ([x, y, z]). Throws, naming file and line,
//     when the header lacks time_s, x, y or z, a row is not as many finite
//     numbers as the header has names, or time_s does not increase.

export function readMotionCsv(text, file) {
  const lines = text.split(/\r?\n/).filter((l) => l.trim() !== '');
  if (lines.length < 2) throw new Error(`${file}: fewer than 2 lines`);
  const columns = lines[0].split(',').map((s) => s.trim());
  for (const name of ['time_s', 'x', 'y', 'z']) {
    if (!columns.includes(name)) throw new Error(`${file}: no column ${name} in header "${lines[0]}"`);
  }
  const rows = [];
  for (let n = 1; n < lines.length; n++) {
    const cells = lines[n].split(',');
    const values = cells.map(Number);
    if (cells.length !== columns.length || values.some((x) => !Number.isFinite(x))) {
      throw new Error(`${file}:${n + 1}: malformed row "${lines[n]}"`);
    }
    const row = Object.fromEntries(columns.map((name, k) => [name, values[k]]));
    if (rows.length && !(row.time_s > rows[rows.length - 1].t)) {
      throw new Error(`${file}:${n + 1}: time_s ${row.time_s} not after the previous row's`);
    }
    rows.push({ ...row, t: row.time_s, p: [row.x, row.y, row.z] });
  }
  return { columns, rows };
}
