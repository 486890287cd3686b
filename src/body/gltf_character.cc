// intomo — the character bridge: a user's glTF 2.0 or VRM file read through
// tinygltf (structure, buffers, skins), and the same file written back with
// one animation added.
//
// Reading: tinygltf parses and checks the file and loads its buffers (data
// URIs, the GLB's BIN chunk, external files only inside the file's own
// folder); images are not decoded. Nodes, parents, rest transforms and the
// world matrices through every parent come from the parsed model, the VRM
// humanoid map from the JSON itself. The JSON is kept as parsed by nlohmann,
// so that writing changes nothing the animation does not need: every
// extension, extra, name and unknown member stays as it was.
//
// Writing: the buffers are merged into one (a GLB's BIN chunk, or the .bin
// of a .gltf), external images embedded as buffer views, the animation's
// key times and rotations appended with their accessors, buffer views and
// one animation (LINEAR rotation channels on the upper arm and forearm).
//
// Everything C++ stays behind the extern "C" functions, which validate their
// inputs and turn every exception into a status and a message.

#include "body/gltf_character.h"
#include "body/rotation.h"

#include <algorithm>
#include <climits>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>  // the shared library: no TINYGLTF_IMPLEMENTATION

namespace {

using json = nlohmann::json;

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
constexpr size_t kMaxNodes = 100000;
// The character's file and the external files it names, together.
constexpr size_t kMaxFileBytes = 192u << 20;
// The JSON alone (a .gltf's, or a GLB's JSON chunk): parsed, kept and
// written back, each byte costs several (a .gltf with large buffers in data:
// URIs belongs in a .glb).
constexpr size_t kMaxJsonBytes = 64u << 20;
// The JSON (a .gltf, or a GLB's JSON chunk), checked on its bytes before any
// parser sees it: nesting deeper than this (a glTF needs fewer than ten
// levels, VRM's extensions a dozen) is refused, since parts of tinygltf and
// of the JSON library recurse once per level; and more values than this
// (each costs a few hundred bytes once parsed twice and kept as tinygltf's
// extras; 20 a node for the most nodes a character may have) is refused
// before the memory is spent.
constexpr size_t kMaxJsonDepth = 256;
constexpr size_t kMaxJsonValues = 20 * kMaxNodes;
// The numbers of a node's transform: a translation, a scale or a matrix
// entry beyond this in size is no character's (a million km in metres), and
// the products through the parents stay far from overflow.
constexpr double kMaxTransformValue = 1e9;
// A rest world transform beyond this in any entry is refused (the scales
// along a chain of nodes multiply).
constexpr double kMaxWorldValue = 1e12;

// The file as read: its JSON and its buffers, and the bytes of images that
// came from URIs (to embed them on writing).
struct Document {
  json doc;
  std::vector<std::vector<unsigned char>> buffers;
  std::map<int, std::vector<unsigned char>> uri_images;
};

struct ReadContext {
  std::string base_dir;  // empty: no external files
  std::string refused;   // why an external file was refused (the first reason)
  uint64_t bytes_left = 0;  // what the external files may still add
  Document *document = nullptr;
  // Buffers served from memory under a name no URI of the file can have
  // (kServedPrefix): the GLB's BIN chunk and the decoded data: URIs.
  std::map<std::string, std::vector<unsigned char>> served;
  // What names each external file (decoded URI -> "image 2"), for messages.
  std::map<std::string, std::string> uri_owner;
};

// Starts the names of buffers served from memory: a URI with a ':' is never
// read as a file (SafeRelative), so none can be one of these.
const char kServedPrefix[] = "intomo:served/";

uint32_t ReadU32(const unsigned char *p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}

std::string ShortNumber(double value);

// --- the file system, as tinygltf sees it ----------------------------------

// An external URI must stay inside the file's folder: no absolute path, no
// "..", no scheme.
bool SafeRelative(const std::string &uri) {
  if (uri.empty() || uri[0] == '/' || uri[0] == '\\') return false;
  if (uri.find(':') != std::string::npos) return false;  // a scheme or a drive
  size_t start = 0;
  while (start <= uri.size()) {
    size_t end = uri.find_first_of("/\\", start);
    if (end == std::string::npos) end = uri.size();
    if (uri.compare(start, end - start, "..") == 0) return false;
    start = end + 1;
  }
  return true;
}

// A URI as tinygltf 2.7 decodes it before it looks for the file (dlib's
// urldecode: '+' is a space, %XX a byte).
std::string UrlDecode(const std::string &uri) {
  auto hex = [](char c) -> int {
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
                                          : c >= 'A' && c <= 'F' ? c - 'A' + 10 : 0;
  };
  std::string out;
  for (size_t i = 0; i < uri.size(); i++) {
    if (uri[i] == '+') {
      out += ' ';
    } else if (uri[i] == '%' && uri.size() > i + 2) {
      out += static_cast<char>(hex(uri[i + 1]) << 4 | hex(uri[i + 2]));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

// What a file that is not a regular file is, for messages.
const char *KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// "image 2 (skin.png)": what names the file at relative, for messages.
std::string Owner(const ReadContext *ctx, const std::string &relative) {
  auto found = ctx->uri_owner.find(relative);
  return (found != ctx->uri_owner.end() ? found->second : std::string("an external file")) +
         " (" + relative + ")";
}

// Sets ctx->refused unless an earlier refusal already says why.
void Refuse(ReadContext *ctx, const std::string &why) {
  if (ctx->refused.empty()) ctx->refused = why;
}

// The path tinygltf asks for, relative to the file's folder, when external
// files are allowed and it stays inside the folder; otherwise false, with
// ctx->refused saying why. tinygltf also looks in the current directory
// ("./URI"): only paths in the file's own folder are answered.
bool InFolder(ReadContext *ctx, const std::string &path, std::string *relative) {
  if (ctx->base_dir.empty()) {
    Refuse(ctx, "it refers to an external file (" + path + "), and a file in memory has no folder");
    return false;
  }
  const std::string prefix =
      ctx->base_dir.back() == '/' ? ctx->base_dir : ctx->base_dir + "/";
  if (path.compare(0, prefix.size(), prefix) != 0) return false;  // not the file's folder
  *relative = path.substr(prefix.size());
  if (!SafeRelative(*relative)) {
    Refuse(ctx, "its URI " + *relative + " leaves the file's folder");
    return false;
  }
  // A symbolic link inside the folder must not lead out of it either.
  char *folder = realpath(ctx->base_dir.c_str(), nullptr);
  char *file = realpath(path.c_str(), nullptr);
  bool inside = true;
  if (folder && file) {
    const std::string f = folder, p = file;
    inside = p.compare(0, f.size(), f) == 0 && (f == "/" || (p.size() > f.size() && p[f.size()] == '/'));
  }
  std::free(folder);
  std::free(file);
  if (!inside) {
    Refuse(ctx, "its URI " + *relative + " leads out of the file's folder (a link)");
    return false;
  }
  return true;
}

// An external file is usable when it is a regular file (never a FIFO, a
// device or a folder: those would block, never end or mean nothing).
// The served buffer path names (tinygltf joins it to the folder first), or
// nullptr.
std::vector<unsigned char> *Served(ReadContext *ctx, const std::string &path) {
  const size_t at = path.find(kServedPrefix);
  if (at == std::string::npos || (at > 0 && path[at - 1] != '/')) return nullptr;
  auto found = ctx->served.find(path.substr(at));
  return found == ctx->served.end() ? nullptr : &found->second;
}

bool FileExistsInFolder(const std::string &path, void *user) {
  auto *ctx = static_cast<ReadContext *>(user);
  if (Served(ctx, path)) return true;
  std::string relative;
  if (!InFolder(ctx, path, &relative)) return false;
  struct stat st;
  if (stat(path.c_str(), &st) != 0) {
    Refuse(ctx, Owner(ctx, relative) +
                    (errno == ENOENT ? " does not exist" : " cannot be read: " +
                                                               std::string(std::strerror(errno))));
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    Refuse(ctx, Owner(ctx, relative) + " is " + KindOf(st.st_mode) +
                    ", not a regular file");
    return false;
  }
  return true;
}

std::string ExpandNothing(const std::string &path, void *) { return path; }

// Reads a regular file of the folder: opened without blocking (a FIFO put in
// its place after the check cannot hang the read), its size checked before
// a byte is read, against what is left of the budget for the character's
// files together.
bool ReadInFolder(std::vector<unsigned char> *out, std::string *err, const std::string &path,
                  void *user) {
  auto *ctx = static_cast<ReadContext *>(user);
  if (std::vector<unsigned char> *served = Served(ctx, path)) {
    *out = std::move(*served);  // tinygltf asks once per buffer
    return true;
  }
  std::string relative;
  auto fail = [&](const std::string &why) {
    Refuse(ctx, why);
    if (err) *err = ctx->refused;
    return false;
  };
  if (!InFolder(ctx, path, &relative)) return fail("its external file " + path + " cannot be read");
  const int fd = open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0)
    return fail(Owner(ctx, relative) + " cannot be read: " + std::strerror(errno));
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const mode_t mode = st.st_mode;
    close(fd);
    return fail(Owner(ctx, relative) + " is " + KindOf(mode) + ", not a regular file");
  }
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > ctx->bytes_left) {
    close(fd);
    return fail(Owner(ctx, relative) + " makes the character's files larger than " +
                std::to_string(kMaxFileBytes >> 20) + " MiB together (it has " +
                std::to_string(size) + " bytes)");
  }
  if (size == 0) {
    close(fd);
    return fail(Owner(ctx, relative) + " is empty");
  }
  out->assign(static_cast<size_t>(size), 0);
  size_t done = 0;
  while (done < out->size()) {
    const ssize_t n = read(fd, out->data() + done, out->size() - done);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n <= 0) break;
    done += static_cast<size_t>(n);
  }
  const int saved = errno;
  close(fd);
  if (done != out->size()) {
    out->clear();
    return fail(Owner(ctx, relative) + " cannot be read" +
                (saved ? ": " + std::string(std::strerror(saved)) : " (it changed while read)"));
  }
  ctx->bytes_left -= size;
  return true;
}

bool RefuseWrite(std::string *err, const std::string &, const std::vector<unsigned char> &,
                 void *) {
  if (err) *err = "writing is not allowed";
  return false;
}

// Images are not decoded; the bytes of those given by a URI are kept to be
// embedded on writing (image.uri is still set then).
bool KeepImageBytes(tinygltf::Image *image, const int index, std::string *, std::string *, int,
                    int, const unsigned char *bytes, int size, void *user) {
  auto *ctx = static_cast<ReadContext *>(user);
  if (image && ctx && ctx->document && !image->uri.empty() && bytes && size > 0)
    ctx->document->uri_images[index].assign(bytes, bytes + size);
  return true;
}

// --- the JSON's shape, before any parser ----------------------------------

// Why the JSON text cannot be handed to a parser ("" when it can): its
// nesting depth and its number of values (arrays, objects, strings, numbers,
// true, false, null; object keys count as strings), counted in one pass over
// the bytes with no recursion. Strings (and the escapes in them) are skipped
// as the parser would read them; text that is not JSON is left to the parser
// to refuse.
std::string JsonShapeProblem(const unsigned char *p, size_t n) {
  size_t depth = 0, values = 0;
  bool in_token = false;
  for (size_t i = 0; i < n; i++) {
    const unsigned char c = p[i];
    switch (c) {
      case '"':
        in_token = false;
        values++;
        for (i++; i < n && p[i] != '"'; i++)
          if (p[i] == '\\') i++;
        break;
      case '[':
      case '{':
        in_token = false;
        values++;
        if (++depth > kMaxJsonDepth)
          return "its JSON nests deeper than " + std::to_string(kMaxJsonDepth) +
                 " levels (at byte " + std::to_string(i) + ")";
        break;
      case ']':
      case '}':
        in_token = false;
        if (depth > 0) depth--;
        break;
      case ' ':
      case '\t':
      case '\n':
      case '\r':
      case ',':
      case ':':
        in_token = false;
        break;
      default:
        if (!in_token) values++;
        in_token = true;
        break;
    }
    if (values > kMaxJsonValues)
      return "its JSON holds more than " + std::to_string(kMaxJsonValues) +
             " values (more than a character of " + std::to_string(kMaxNodes) +
             " nodes needs)";
  }
  return "";
}

// --- what tinygltf is given ------------------------------------------------

// base64 as tinygltf decodes it: up to the first '=' or other character that
// is not base64; a partial group of k characters gives k - 1 bytes.
std::vector<unsigned char> Base64Decode(const char *p, size_t n) {
  static const std::string kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  signed char table[256];
  std::memset(table, -1, sizeof table);
  for (size_t k = 0; k < kAlphabet.size(); k++)
    table[static_cast<unsigned char>(kAlphabet[k])] = static_cast<signed char>(k);
  std::vector<unsigned char> out;
  out.reserve(n / 4 * 3 + 3);
  uint32_t bits = 0;
  int count = 0;
  for (size_t i = 0; i < n; i++) {
    const int v = table[static_cast<unsigned char>(p[i])];
    if (v < 0) break;
    bits = (bits << 6) | static_cast<uint32_t>(v);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out.push_back(static_cast<unsigned char>((bits >> count) & 0xFF));
    }
  }
  return out;
}

// Whether a member is kept out of the JSON tinygltf is given: intomo keeps
// extras and extensions in its own parse (for the writer and the VRM map),
// and tinygltf would turn every value in them into a Value of some 150
// bytes (a 66 MB file of short strings in extras took 960 MB to load).
bool LeftOutOfLean(const std::string &key) { return key == "extras" || key == "extensions"; }

// Appends an object member's key and its colon, after a comma unless it is
// the first member.
void AppendKey(const std::string &key, bool *first, std::string *out) {
  if (!*first) out->push_back(',');
  *first = false;
  *out += json(key).dump();
  out->push_back(':');
}

// v as JSON text, without any member LeftOutOfLean at any depth. The depth
// is bounded by JsonShapeProblem before this recursion.
void AppendLean(const json &v, std::string *out) {
  if (v.is_object()) {
    out->push_back('{');
    bool first = true;
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (LeftOutOfLean(it.key())) continue;
      AppendKey(it.key(), &first, out);
      AppendLean(it.value(), out);
    }
    out->push_back('}');
  } else if (v.is_array()) {
    out->push_back('[');
    for (size_t k = 0; k < v.size(); k++) {
      if (k) out->push_back(',');
      AppendLean(v[k], out);
    }
    out->push_back(']');
  } else {
    *out += v.dump(-1, ' ', false, json::error_handler_t::replace);
  }
}

// Buffer i served from memory when it is the GLB's BIN chunk (bin, nullptr
// when the file is a .gltf or the GLB has none) or a base64 data: URI: *uri
// the name the callbacks serve it under, its bytes in ctx->served, exactly
// as tinygltf would load them; *uri left empty for a buffer tinygltf loads
// itself. "" when all is well, else why the file is refused.
std::string ServeBuffer(const json &buffer, size_t i, bool glb, const unsigned char *bin,
                        size_t bin_size, ReadContext *ctx, std::string *uri) {
  const bool has_uri = buffer.is_object() && buffer.contains("uri");
  const bool sized = buffer.is_object() && buffer.contains("byteLength") &&
                     buffer["byteLength"].is_number_unsigned();
  const std::string key = kServedPrefix + std::to_string(i);
  const std::string label = "buffer " + std::to_string(i);
  if (glb && !has_uri && sized) {
    const uint64_t length = buffer["byteLength"].get<uint64_t>();
    if (!bin) return label + " is the GLB's BIN chunk, and the GLB has none";
    if (length > bin_size)
      return label + " claims " + std::to_string(length) + " bytes of the GLB's BIN chunk, which holds " +
             std::to_string(bin_size);
    if (length == 0) return label + " is empty";
    ctx->served[key].assign(bin, bin + length);
    *uri = key;
  } else if (has_uri && buffer["uri"].is_string() && sized &&
             tinygltf::IsDataURI(buffer["uri"].get_ref<const std::string &>())) {
    const std::string &data = buffer["uri"].get_ref<const std::string &>();
    const size_t comma = data.find(',');
    std::vector<unsigned char> bytes =
        Base64Decode(data.data() + comma + 1, data.size() - comma - 1);
    const uint64_t length = buffer["byteLength"].get<uint64_t>();
    if (bytes.size() != length)
      return label + ": its data URI holds " + std::to_string(bytes.size()) +
             " bytes, not its byteLength " + std::to_string(length);
    ctx->served[key] = std::move(bytes);
    *uri = key;
  }
  return "";
}

// The buffers array as tinygltf is given it: each served from memory
// (ServeBuffer) with its uri the name it is served under, the others lean.
std::string AppendLeanBuffers(const json &buffers, bool glb, const unsigned char *bin,
                              size_t bin_size, ReadContext *ctx, std::string *text) {
  text->push_back('[');
  for (size_t i = 0; i < buffers.size(); i++) {
    if (i) text->push_back(',');
    const json &buffer = buffers[i];
    std::string uri;
    const std::string problem = ServeBuffer(buffer, i, glb, bin, bin_size, ctx, &uri);
    if (!problem.empty()) return problem;
    if (uri.empty()) {
      AppendLean(buffer, text);
      continue;
    }
    text->push_back('{');
    bool first_member = true;
    for (auto m = buffer.begin(); m != buffer.end(); ++m) {
      if (m.key() == "uri" || LeftOutOfLean(m.key())) continue;
      AppendKey(m.key(), &first_member, text);
      AppendLean(m.value(), text);
    }
    AppendKey("uri", &first_member, text);
    *text += json(uri).dump();
    text->push_back('}');
  }
  text->push_back(']');
  return "";
}

// The JSON text tinygltf is given (AppendLean), with every buffer that is
// the GLB's BIN chunk or a base64 data: URI given a URI the callbacks serve
// from memory (tinygltf would copy a data: URI three times while decoding
// it), and every buffer it loads then exactly as tinygltf would. bin is the
// BIN chunk (nullptr when the file is a .gltf or the GLB has none). "" when
// all is well, else why the file is refused.
std::string LeanForTinygltf(const json &doc, bool glb, const unsigned char *bin, size_t bin_size,
                            ReadContext *ctx, std::string *text) {
  text->push_back('{');
  bool first = true;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (LeftOutOfLean(it.key())) continue;
    AppendKey(it.key(), &first, text);
    if (it.key() != "buffers" || !it.value().is_array()) {
      AppendLean(it.value(), text);
      continue;
    }
    const std::string problem = AppendLeanBuffers(it.value(), glb, bin, bin_size, ctx, text);
    if (!problem.empty()) return problem;
  }
  text->push_back('}');
  return "";
}

// --- matrices -----------------------------------------------------------------

// The length of v (count numbers) without overflow or underflow on the way:
// the squares are summed after dividing by the largest magnitude.
double Norm(const double *v, int count) {
  double largest = 0.0;
  for (int k = 0; k < count; k++) largest = std::fmax(largest, std::fabs(v[k]));
  if (!(largest > 0.0) || !std::isfinite(largest)) return largest;
  double sum = 0.0;
  for (int k = 0; k < count; k++) sum += (v[k] / largest) * (v[k] / largest);
  return largest * std::sqrt(sum);
}

// Makes q (x y z w) a unit quaternion; false when it is zero or not finite.
// Any finite non-zero quaternion has a direction, however large or small its
// numbers (1e300 or 1e-300: squaring them first overflows to infinity or
// underflows to 0).
bool NormaliseQuaternion(double q[4]) {
  double largest = 0.0;
  for (int k = 0; k < 4; k++) {
    if (!std::isfinite(q[k])) return false;
    largest = std::fmax(largest, std::fabs(q[k]));
  }
  if (!(largest > 0.0)) return false;
  for (int k = 0; k < 4; k++) q[k] /= largest;
  const double norm = Norm(q, 4);
  for (int k = 0; k < 4; k++) q[k] /= norm;
  return true;
}

// Quaternion (x y z w) of the rotation part of m (columns normalised; a
// negative determinant flips the third column).
void RotationOf(const double m[16], double q[4], double scale[3]) {
  double c[3][3];
  int zero[3], zeros = 0;
  for (int k = 0; k < 3; k++) {
    double n = Norm(&m[k * 4], 3);
    scale[k] = n;
    zero[k] = !(n > 0.0);
    zeros += zero[k];
    for (int r = 0; r < 3; r++) c[k][r] = n > 0.0 ? m[k * 4 + r] / n : 0.0;
  }
  // A column of scale 0 has no direction: the rotation's comes from the two
  // others (a matrix that hides a node by a zero scale still turns it), or
  // from any right-handed frame around the one there is.
  auto cross = [](const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
    const double n = Norm(out, 3);
    for (int r = 0; r < 3; r++) out[r] = n > 0.0 ? out[r] / n : 0.0;
  };
  if (zeros == 1) {
    const int k = zero[0] ? 0 : zero[1] ? 1 : 2;
    cross(c[(k + 1) % 3], c[(k + 2) % 3], c[k]);
  } else if (zeros >= 2) {
    int keep = zero[0] ? (zero[1] ? 2 : 1) : 0;
    if (zeros == 3) {
      keep = 0;
      c[0][0] = 1.0;
    }
    const int a = (keep + 1) % 3, b = (keep + 2) % 3;
    // Any unit vector at right angles to c[keep], then the third.
    const double *u = c[keep];
    const double other[3] = {std::fabs(u[0]) < 0.9 ? 1.0 : 0.0, std::fabs(u[0]) < 0.9 ? 0.0 : 1.0, 0.0};
    cross(u, other, c[a]);
    cross(u, c[a], c[b]);  // right-handed: c[keep] x c[a] = c[b]
  }
  const double det = c[0][0] * (c[1][1] * c[2][2] - c[2][1] * c[1][2]) -
                     c[1][0] * (c[0][1] * c[2][2] - c[2][1] * c[0][2]) +
                     c[2][0] * (c[0][1] * c[1][2] - c[1][1] * c[0][2]);
  if (det < 0.0) {
    scale[2] = -scale[2];
    for (int r = 0; r < 3; r++) c[2][r] = -c[2][r];
  }
  intomo_quaternion_from_columns(c[0], c[1], c[2], q);
}

// Why a node's matrix is not one glTF allows, or "": it must be a
// translation, a rotation and a scale (glTF 2.0, 5.25): its last row 0 0 0 1
// (else points are divided by what the players ignore) and its columns at
// right angles (else it shears, which no TRS reproduces: the clip, whose
// animated joints must use TRS, would move them).
std::string MatrixProblem(const std::vector<double> &m) {
  if (m.size() != 16) return "";
  if (std::fabs(m[3]) > 1e-6 || std::fabs(m[7]) > 1e-6 || std::fabs(m[11]) > 1e-6 ||
      std::fabs(m[15] - 1.0) > 1e-6)
    return "its matrix's last row is " + ShortNumber(m[3]) + " " + ShortNumber(m[7]) + " " +
           ShortNumber(m[11]) + " " + ShortNumber(m[15]) +
           ", not 0 0 0 1 (glTF's matrices are a translation, a rotation and a scale)";
  for (int a = 0; a < 3; a++)
    for (int b = a + 1; b < 3; b++) {
      double dot = 0.0;
      const double na = Norm(&m[4 * a], 3), nb = Norm(&m[4 * b], 3);
      for (int r = 0; r < 3; r++) dot += (m[4 * a + r] / (na > 0 ? na : 1)) * (m[4 * b + r] / (nb > 0 ? nb : 1));
      if (std::fabs(dot) > 1e-3)
        return "its matrix shears (columns " + std::to_string(a + 1) + " and " +
               std::to_string(b + 1) +
               " are not at right angles; glTF's matrices are a translation, a rotation and a "
               "scale)";
    }
  return "";
}

bool AllFinite(const std::vector<double> &v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

// --- the body's surface --------------------------------------------------------

// Vertices read from the file at most, and kept for the body model (evenly
// subsampled beyond that).
constexpr size_t kMaxSurfaceRead = 4000000;
constexpr size_t kMaxSurfaceKept = 60000;

// An accessor's elements as floats (components each): normalised integers
// mapped to [0, 1] or [-1, 1], other integers as their values. False when the
// accessor, its view or its buffer do not hold what it claims, or it is sparse.
bool AccessorValues(const tinygltf::Model &model,
                    const std::vector<std::vector<unsigned char>> &buffers, int index,
                    int components, std::vector<float> *out) {
  out->clear();
  if (index < 0 || static_cast<size_t>(index) >= model.accessors.size()) return false;
  const tinygltf::Accessor &a = model.accessors[index];
  if (a.sparse.isSparse || a.bufferView < 0 ||
      static_cast<size_t>(a.bufferView) >= model.bufferViews.size())
    return false;
  if (tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type)) != components) return false;
  const int size = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  if (size <= 0) return false;
  const tinygltf::BufferView &view = model.bufferViews[a.bufferView];
  if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= buffers.size()) return false;
  const std::vector<unsigned char> &data = buffers[view.buffer];
  const size_t element = static_cast<size_t>(size) * components;
  const size_t stride = view.byteStride ? view.byteStride : element;
  if (a.count == 0) return true;
  if (a.count > kMaxSurfaceRead || stride < element || stride > 4096) return false;
  if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset) return false;
  if (a.byteOffset > view.byteLength ||
      stride * (a.count - 1) + element > view.byteLength - a.byteOffset)
    return false;
  const unsigned char *base = data.data() + view.byteOffset + a.byteOffset;
  out->resize(a.count * components);
  for (size_t i = 0; i < a.count; i++) {
    const unsigned char *p = base + i * stride;
    for (int c = 0; c < components; c++) {
      const unsigned char *q = p + c * size;
      float v = 0.0f;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: std::memcpy(&v, q, 4); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = a.normalized ? q[0] / 255.0f : q[0]; break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
          const float b = static_cast<float>(static_cast<int8_t>(q[0]));
          v = a.normalized ? std::fmax(b / 127.0f, -1.0f) : b;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t u;
          std::memcpy(&u, q, 2);
          v = a.normalized ? u / 65535.0f : u;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
          int16_t u;
          std::memcpy(&u, q, 2);
          v = a.normalized ? std::fmax(u / 32767.0f, -1.0f) : u;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t u;
          std::memcpy(&u, q, 4);
          v = static_cast<float>(u);
          break;
        }
        default: return false;
      }
      (*out)[i * components + c] = v;
    }
  }
  return true;
}

void Transform(const double m[16], const float v[3], double out[3]) {
  for (int r = 0; r < 3; r++)
    out[r] = m[r] * v[0] + m[4 + r] * v[1] + m[8 + r] * v[2] + m[12 + r];
}

using Buffers = std::vector<std::vector<unsigned char>>;

// The surface as it is read: the skinned and the rigid points, the
// triangles of each list as indices into it (for the points between
// vertices, Densified), and the accessors' values, kept between
// primitives so that each read reuses the memory of the last.
struct SurfaceRead {
  std::vector<intomo_surface_point> skinned, rigid;
  std::vector<uint32_t> skinned_triangles, rigid_triangles;
  std::vector<float> positions, joints, weights, inverse_bind, indices;
  size_t read = 0;  // vertices read so far, at most kMaxSurfaceRead
};

// A skin's joint matrices at rest (J = joint world x inverse bind, the
// inverse bind the identity when the skin's accessor does not hold one a
// joint), 16 numbers a joint of the skin; a joint that is no node keeps 0.
std::vector<double> JointMatrices(const tinygltf::Model &model, const Buffers &buffers,
                                  const std::vector<double> &world, const tinygltf::Skin &skin,
                                  std::vector<float> *inverse_bind) {
  const size_t count = skin.joints.size();
  std::vector<double> joint_matrix(16 * count, 0.0);
  const bool ibm = skin.inverseBindMatrices >= 0 &&
                   AccessorValues(model, buffers, skin.inverseBindMatrices, 16, inverse_bind) &&
                   inverse_bind->size() >= 16 * count;
  for (size_t k = 0; k < count; k++) {
    const int j = skin.joints[k];
    if (j < 0 || static_cast<size_t>(j) >= model.nodes.size()) continue;
    double inverse[16];
    for (int e = 0; e < 16; e++)
      inverse[e] = ibm ? (*inverse_bind)[16 * k + e] : (e % 5 == 0 ? 1.0 : 0.0);
    intomo_matrix_multiply(&world[16 * j], inverse, &joint_matrix[16 * k]);
  }
  return joint_matrix;
}

// Where a skinned vertex p lies at rest (its four joints and weights:
// sum of w J p over the weights, divided by their sum), and its heaviest
// joint; false when no weight carries it to a node.
bool SkinnedVertex(const tinygltf::Skin &skin, const std::vector<double> &joint_matrix,
                   size_t node_count, const float p[3], const float joints[4],
                   const float weights[4], double at[3], unsigned *joint) {
  double total = 0.0, heaviest = 0.0;
  long heaviest_joint = -1;
  for (int c = 0; c < 4; c++) {
    const double w = weights[c];
    const size_t k = static_cast<size_t>(joints[c]);
    if (!(w > 0.0) || k >= skin.joints.size()) continue;
    double moved[3];
    Transform(&joint_matrix[16 * k], p, moved);
    for (int d = 0; d < 3; d++) at[d] += w * moved[d];
    total += w;
    if (w > heaviest) {
      heaviest = w;
      heaviest_joint = skin.joints[k];
    }
  }
  if (!(total > 0.0) || heaviest_joint < 0 || static_cast<size_t>(heaviest_joint) >= node_count)
    return false;
  for (int d = 0; d < 3; d++) at[d] /= total;
  *joint = static_cast<unsigned>(heaviest_joint);
  return true;
}

// A point the body model can use: finite and within 1e15 of the origin on
// each axis.
bool UsablePoint(const double at[3]) {
  return std::isfinite(at[0]) && std::isfinite(at[1]) && std::isfinite(at[2]) &&
         !(std::fabs(at[0]) > 1e15) && !(std::fabs(at[1]) > 1e15) && !(std::fabs(at[2]) > 1e15);
}

// The triangles of a TRIANGLES primitive (indexed or not) whose three
// corners were kept, as indices into their list (placed: where each of the
// primitive's count vertices went, UINT32_MAX when dropped).
void AppendTriangles(const tinygltf::Model &model, const Buffers &buffers,
                     const tinygltf::Primitive &primitive, size_t count,
                     const std::vector<uint32_t> &placed, std::vector<float> *indices,
                     std::vector<uint32_t> *triangles) {
  const bool indexed = primitive.indices >= 0;
  if (indexed && !AccessorValues(model, buffers, primitive.indices, 1, indices)) return;
  const size_t corners = indexed ? indices->size() : count;
  for (size_t k = 0; k + 2 < corners && triangles->size() < 3 * kMaxSurfaceRead; k += 3) {
    uint32_t tri[3];
    bool whole = true;
    for (int c = 0; c < 3; c++) {
      const size_t v = indexed ? static_cast<size_t>((*indices)[k + c]) : k + c;
      whole = whole && v < count && placed[v] != UINT32_MAX;
      tri[c] = whole ? placed[v] : 0;
    }
    if (whole) triangles->insert(triangles->end(), tri, tri + 3);
  }
}

// One primitive of the mesh on node `node` (skin and joint_matrix: its
// skin, or nullptr): its vertices at rest added to the skinned list when
// they carry joints and weights of the skin, else to the rigid list (each
// with the node), and its triangles. Points and lines add nothing.
void ReadPrimitive(const tinygltf::Model &model, const Buffers &buffers,
                   const std::vector<double> &world, size_t node, const tinygltf::Skin *skin,
                   const std::vector<double> &joint_matrix, const tinygltf::Primitive &primitive,
                   SurfaceRead *r) {
  if (primitive.mode >= 0 && primitive.mode < TINYGLTF_MODE_TRIANGLES) return;  // points, lines
  auto position = primitive.attributes.find("POSITION");
  if (position == primitive.attributes.end() ||
      !AccessorValues(model, buffers, position->second, 3, &r->positions))
    return;
  const size_t count = std::min(r->positions.size() / 3, kMaxSurfaceRead - r->read);
  r->read += count;
  auto joint_attribute = primitive.attributes.find("JOINTS_0");
  auto weight_attribute = primitive.attributes.find("WEIGHTS_0");
  const bool skinning = skin && joint_attribute != primitive.attributes.end() &&
                        weight_attribute != primitive.attributes.end() &&
                        AccessorValues(model, buffers, joint_attribute->second, 4, &r->joints) &&
                        AccessorValues(model, buffers, weight_attribute->second, 4, &r->weights) &&
                        r->joints.size() >= 4 * count && r->weights.size() >= 4 * count;
  // Where each vertex went in its list (UINT32_MAX: dropped).
  std::vector<uint32_t> placed(count, UINT32_MAX);
  std::vector<intomo_surface_point> &list = skinning ? r->skinned : r->rigid;
  for (size_t v = 0; v < count; v++) {
    const float *p = &r->positions[3 * v];
    double at[3] = {0, 0, 0};
    intomo_surface_point point{};
    if (skinning) {
      if (!SkinnedVertex(*skin, joint_matrix, model.nodes.size(), p, &r->joints[4 * v],
                         &r->weights[4 * v], at, &point.joint))
        continue;
    } else {
      Transform(&world[16 * node], p, at);
      point.joint = static_cast<unsigned>(node);
    }
    if (!UsablePoint(at)) continue;
    for (int d = 0; d < 3; d++) point.position_m[d] = static_cast<float>(at[d]);
    if (list.size() < UINT32_MAX) placed[v] = static_cast<uint32_t>(list.size());
    list.push_back(point);
  }
  // The triangles (TRIANGLES only; strips and fans give their vertices).
  if (primitive.mode != -1 && primitive.mode != TINYGLTF_MODE_TRIANGLES) return;
  AppendTriangles(model, buffers, primitive, count, placed, &r->indices,
                  skinning ? &r->skinned_triangles : &r->rigid_triangles);
}

// The diagonal of the box around the points (not empty).
double SurfaceExtent(const std::vector<intomo_surface_point> &list) {
  float lo[3] = {list[0].position_m[0], list[0].position_m[1], list[0].position_m[2]};
  float hi[3] = {lo[0], lo[1], lo[2]};
  for (const intomo_surface_point &p : list)
    for (int d = 0; d < 3; d++) {
      lo[d] = std::fmin(lo[d], p.position_m[d]);
      hi[d] = std::fmax(hi[d], p.position_m[d]);
    }
  return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                   (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

// How many steps an edge of the triangle a b c is cut into so that its
// points lie about every spacing (up to 24; 0 when its longest edge is
// shorter than two spacings, and the triangle adds no point).
int TriangleSteps(const intomo_surface_point &a, const intomo_surface_point &b,
                  const intomo_surface_point &c, double spacing) {
  double longest = 0.0;
  const intomo_surface_point *corner[3] = {&a, &b, &c};
  for (int e = 0; e < 3; e++) {
    const float *p = corner[e]->position_m, *q = corner[(e + 1) % 3]->position_m;
    longest = std::fmax(longest, std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                                           (p[2] - q[2]) * (p[2] - q[2])));
  }
  const int steps = static_cast<int>(std::fmin(std::ceil(longest / spacing), 24.0));
  return steps < 2 ? 0 : steps;
}

// The points a triangle cut into `steps` adds: the grid's points but its
// three corners.
size_t FilledCount(int steps) {
  return steps < 2 ? 0 : static_cast<size_t>((steps + 1) * (steps + 2) / 2 - 3);
}

// The surface densified: the vertices of list, then, triangle by triangle
// while fewer than kMaxSurfaceRead points have been made, points inside
// each large triangle about every 1/150 of the surface's extent, so that a
// box's face is there and not only its corners; each point inside carried
// by the joint of its nearest corner. Of that sequence only every step-th
// point is kept (the first, the step+1-th, ...): the dense list itself is
// never built, so that a large mesh costs no memory for points dropped.
class Densified {
 public:
  Densified(const std::vector<intomo_surface_point> &list, const std::vector<uint32_t> &triangles)
      : list_(list), triangles_(triangles) {
    spacing_ = list.empty() || triangles.empty() ? 0.0 : SurfaceExtent(list) / 150.0;
  }

  // How many points the densified surface has.
  size_t Count() const {
    size_t total = list_.size();
    if (!(spacing_ > 0.0)) return total;
    for (size_t k = 0; k + 2 < triangles_.size() && total < kMaxSurfaceRead; k += 3)
      if (Whole(k))
        total += FilledCount(TriangleSteps(Corner(k, 0), Corner(k, 1), Corner(k, 2), spacing_));
    return total;
  }

  // Points 0, step, 2 step, ... of it into to (room for all of them); how
  // many were written.
  size_t Keep(size_t step, intomo_surface_point *to) const {
    size_t next = 0, k_out = 0;
    for (; next < list_.size(); next += step) to[k_out++] = list_[next];
    if (!(spacing_ > 0.0)) return k_out;
    size_t made = list_.size();
    for (size_t k = 0; k + 2 < triangles_.size() && made < kMaxSurfaceRead; k += 3) {
      if (!Whole(k)) continue;
      const intomo_surface_point &a = Corner(k, 0), &b = Corner(k, 1), &c = Corner(k, 2);
      const int steps = TriangleSteps(a, b, c, spacing_);
      const size_t adds = FilledCount(steps);
      if (next < made + adds) Fill(a, b, c, steps, made, step, &next, to, &k_out);
      made += adds;
    }
    return k_out;
  }

 private:
  bool Whole(size_t k) const {
    return triangles_[k] < list_.size() && triangles_[k + 1] < list_.size() &&
           triangles_[k + 2] < list_.size();
  }
  const intomo_surface_point &Corner(size_t k, int c) const { return list_[triangles_[k + c]]; }

  // The triangle's points (numbered from first in the sequence) that are
  // the next to keep, each step after the last. Row i of the grid holds the
  // points (i, j), j = 0 .. steps - i, but its corners: (0, 0) and
  // (0, steps) in row 0, row `steps` only the corner (steps, 0).
  static void Fill(const intomo_surface_point &a, const intomo_surface_point &b,
                   const intomo_surface_point &c, int steps, size_t first, size_t step,
                   size_t *next, intomo_surface_point *to, size_t *k_out) {
    size_t index = first;  // the sequence's number of the row's first point
    for (int i = 0; i < steps; i++) {
      const int j_first = i == 0 ? 1 : 0, j_last = i == 0 ? steps - 1 : steps - i;
      const size_t row = static_cast<size_t>(j_last - j_first + 1);
      for (; *next < index + row; *next += step) {
        const int j = j_first + static_cast<int>(*next - index), l = steps - i - j;
        const double u = static_cast<double>(i) / steps, v = static_cast<double>(j) / steps,
                     w = static_cast<double>(l) / steps;
        intomo_surface_point p{};
        for (int d = 0; d < 3; d++)
          p.position_m[d] = static_cast<float>(u * a.position_m[d] + v * b.position_m[d] +
                                               w * c.position_m[d]);
        p.joint = u >= v && u >= w ? a.joint : v >= w ? b.joint : c.joint;
        to[(*k_out)++] = p;
      }
      index += row;
    }
  }

  const std::vector<intomo_surface_point> &list_;
  const std::vector<uint32_t> &triangles_;
  double spacing_;
};

// At most kMaxSurfaceKept points of the densified surface, evenly, into a
// new array *to (std::free; left alone when it has none); false when out of
// memory.
bool KeepEvenly(const Densified &surface, intomo_surface_point **to, size_t *count) {
  const size_t total = surface.Count();
  const size_t step = total > kMaxSurfaceKept ? (total + kMaxSurfaceKept - 1) / kMaxSurfaceKept : 1;
  const size_t kept = (total + step - 1) / step;
  *count = 0;
  if (kept == 0) return true;
  // (malloc, not calloc: Keep writes every one of them, as Count counted)
  *to = static_cast<intomo_surface_point *>(std::malloc(kept * sizeof **to));
  if (!*to) return false;
  const size_t written = surface.Keep(step, *to);
  if (written < kept) std::memset(*to + written, 0, (kept - written) * sizeof **to);
  *count = kept;
  return true;
}

// The body's surface at rest: the skinned vertices posed by their skin at
// the nodes' rest (v = sum of w J v, J = joint world x inverse bind), each
// with its heaviest joint; when no mesh is skinned, every mesh's vertices in
// the world, each with the node carrying the mesh (the body model keeps
// those under its skeleton). A primitive the reader cannot take apart
// (sparse, or an accessor that does not fit its buffer) adds nothing.
intomo_status ReadSurface(const tinygltf::Model &model, const Buffers &buffers,
                          const std::vector<double> &world,
                          const std::string &name, intomo_character *out, intomo_error *err) {
  SurfaceRead r;
  for (size_t i = 0; i < model.nodes.size() && r.read < kMaxSurfaceRead; i++) {
    const tinygltf::Node &node = model.nodes[i];
    if (node.mesh < 0 || static_cast<size_t>(node.mesh) >= model.meshes.size()) continue;
    const bool has_skin = node.skin >= 0 && static_cast<size_t>(node.skin) < model.skins.size();
    const tinygltf::Skin *skin = has_skin ? &model.skins[node.skin] : nullptr;
    const std::vector<double> joint_matrix =
        skin ? JointMatrices(model, buffers, world, *skin, &r.inverse_bind) : std::vector<double>();
    for (const tinygltf::Primitive &primitive : model.meshes[node.mesh].primitives)
      ReadPrimitive(model, buffers, world, i, skin, joint_matrix, primitive, &r);
  }
  const Densified skinned(r.skinned, r.skinned_triangles), rigid(r.rigid, r.rigid_triangles);
  out->surface_kind = r.skinned.empty() ? INTOMO_SURFACE_MESHES : INTOMO_SURFACE_SKINNED;
  if (!KeepEvenly(r.skinned.empty() ? rigid : skinned, &out->surface, &out->surface_count) ||
      (!r.skinned.empty() && !KeepEvenly(rigid, &out->attached, &out->attached_count)))
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name.c_str());
  return INTOMO_OK;
}

// --- reading --------------------------------------------------------------------

intomo_status Fail(intomo_error *err, intomo_status status, const std::string &name,
                   const std::string &why) {
  return intomo_error_set(err, status, "%s: %s", name.c_str(), why.c_str());
}

// "node 3 (UpperArm.R)", or "node 3" when it has no name, for messages (a
// long name is cut, between UTF-8 characters).
std::string NodeLabel(const json &doc, size_t index) {
  std::string label = "node " + std::to_string(index);
  if (!doc.contains("nodes") || !doc["nodes"].is_array() || index >= doc["nodes"].size())
    return label;
  const json &node = doc["nodes"][index];
  if (!node.is_object() || !node.contains("name") || !node["name"].is_string()) return label;
  std::string text = node["name"].get<std::string>();
  if (text.empty()) return label;
  constexpr size_t kMaxShown = 64;
  if (text.size() > kMaxShown) {
    size_t cut = kMaxShown;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) cut--;
    text = text.substr(0, cut) + "...";
  }
  return label + " (" + text + ")";
}

// "1e+09", as %g writes it.
std::string ShortNumber(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

// "[1, 1e+300, 1]", at most four numbers shown.
std::string NumbersText(const std::vector<double> &values) {
  std::string text = "[";
  for (size_t k = 0; k < values.size() && k < 4; k++)
    text += (k ? ", " : "") + ShortNumber(values[k]);
  return text + (values.size() > 4 ? ", ...]" : "]");
}

// The index of the first number that is not finite or beyond
// kMaxTransformValue in size, else -1.
long OutOfRange(const std::vector<double> &values) {
  for (size_t k = 0; k < values.size(); k++)
    if (!(std::fabs(values[k]) <= kMaxTransformValue)) return static_cast<long>(k);
  return -1;
}

// Why the character cannot be used for the extensions it relies on, or "":
// glTF says a loader that does not know an extension the file requires must
// refuse the file, since the file means something else without it (an
// unknown one might move nodes intomo reads). EXT/KHR_meshopt_compression
// keep their own buffer index and offset, which intomo's merging of the
// buffers into one would leave pointing at the wrong bytes, so they are
// refused used or required. Extensions the clip keeps but the preview page
// cannot show are refused by intomo_character_preview_problem only.
std::string ExtensionProblem(const json &doc) {
  static const char *const kKnown[] = {
      // Those three.js 0.187's GLTFLoader (the preview page) reads itself,
      "KHR_lights_punctual", "KHR_materials_clearcoat", "KHR_materials_diffuse_roughness",
      "KHR_materials_dispersion", "KHR_materials_ior", "KHR_materials_sheen",
      "KHR_materials_specular", "KHR_materials_transmission", "KHR_materials_iridescence",
      "KHR_materials_anisotropy", "KHR_materials_unlit", "KHR_materials_volume",
      "KHR_texture_transform", "KHR_mesh_quantization", "KHR_materials_emissive_strength",
      "EXT_materials_bump", "EXT_texture_webp", "EXT_texture_avif", "EXT_mesh_gpu_instancing",
      // materials variants and metadata (nothing that moves a node),
      "KHR_materials_variants", "KHR_xmp_json_ld", "KHR_materials_pbrSpecularGlossiness",
      // VRM's,
      "VRM", "VRMC_vrm", "VRMC_springBone", "VRMC_springBone_extended_collider",
      "VRMC_materials_mtoon", "VRMC_materials_hdr_emissiveMultiplier", "VRMC_node_constraint",
      "VRMC_vrm_animation",
      // and those the clip keeps but the page cannot show (see
      // intomo_character_preview_problem).
      "KHR_draco_mesh_compression", "KHR_texture_basisu"};
  auto names = [&](const char *member) {
    std::vector<std::string> out;
    if (doc.contains(member) && doc[member].is_array())
      for (const json &e : doc[member])
        if (e.is_string()) out.push_back(e.get<std::string>());
    return out;
  };
  for (const char *member : {"extensionsUsed", "extensionsRequired"})
    for (const std::string &e : names(member))
      if (e == "EXT_meshopt_compression" || e == "KHR_meshopt_compression")
        return std::string("it ") + (std::strcmp(member, "extensionsRequired") == 0 ? "requires " : "uses ") + e +
               ", whose compressed buffer views intomo cannot keep when it merges the file's "
               "buffers into the clip's";
  for (const std::string &e : names("extensionsRequired")) {
    bool known = false;
    for (const char *k : kKnown) known = known || e == k;
    if (!known)
      return "it requires the extension " + e +
             ", which intomo does not know (the file may mean something intomo cannot read)";
  }
  return "";
}

// The VRM humanoid map: node indices of the bones intomo uses. VRM 0.x
// lists {bone, node} records; VRM 1.0 keys an object by bone name. The
// thumb's first joint is thumbProximal in 0.x and thumbMetacarpal in 1.0.
void ReadVrmMap(const json &doc, intomo_character_file_facts *facts, int *version) {
  static const char *const kTrunk[INTOMO_VRM_TRUNK_COUNT] = {"hips", "spine", "chest",
                                                             "upperChest", "neck", "head"};
  static const char *const kSide[INTOMO_VRM_SIDE_COUNT] = {
      "Shoulder",       "UpperArm",       "LowerArm",       "Hand",
      "MiddleProximal", "IndexProximal",  "LittleProximal", "ThumbProximal",
      "UpperLeg",       "LowerLeg",       "Foot"};
  static const char *const kSideWord[2] = {"right", "left"};
  for (long &b : facts->vrm_trunk) b = -1;
  for (auto &side : facts->vrm_side)
    for (long &b : side) b = -1;
  *version = 0;
  auto assign = [&](const std::string &bone, long node) {
    for (int b = 0; b < INTOMO_VRM_TRUNK_COUNT; b++)
      if (bone == kTrunk[b]) facts->vrm_trunk[b] = node;
    for (int s = 0; s < 2; s++)
      for (int b = 0; b < INTOMO_VRM_SIDE_COUNT; b++) {
        const std::string name = std::string(kSideWord[s]) + kSide[b];
        if (bone == name || (b == INTOMO_VRM_THUMB_PROXIMAL &&
                             bone == std::string(kSideWord[s]) + "ThumbMetacarpal"))
          facts->vrm_side[s][b] = node;
      }
  };
  if (!doc.is_object() || !doc.contains("extensions") || !doc["extensions"].is_object()) return;
  const json &ext = doc["extensions"];
  if (ext.contains("VRMC_vrm") && ext["VRMC_vrm"].is_object()) {
    *version = 2;
    const json &vrm = ext["VRMC_vrm"];
    if (vrm.contains("humanoid") && vrm["humanoid"].is_object() &&
        vrm["humanoid"].contains("humanBones") && vrm["humanoid"]["humanBones"].is_object()) {
      for (const auto &item : vrm["humanoid"]["humanBones"].items()) {
        const json &bone = item.value();
        if (bone.is_object() && bone.contains("node") && bone["node"].is_number_integer())
          assign(item.key(), bone["node"].get<long>());
      }
    }
  } else if (ext.contains("VRM") && ext["VRM"].is_object()) {
    *version = 1;
    const json &vrm = ext["VRM"];
    if (vrm.contains("humanoid") && vrm["humanoid"].is_object() &&
        vrm["humanoid"].contains("humanBones") && vrm["humanoid"]["humanBones"].is_array()) {
      for (const json &bone : vrm["humanoid"]["humanBones"]) {
        if (!bone.is_object() || !bone.contains("bone") || !bone["bone"].is_string() ||
            !bone.contains("node") || !bone["node"].is_number_integer())
          continue;
        assign(bone["bone"].get<std::string>(), bone["node"].get<long>());
      }
    }
  }
}

// Where a file's JSON and its BIN chunk lie in its bytes (a .gltf: all of
// it JSON, no BIN chunk).
struct Chunks {
  const unsigned char *json = nullptr;
  size_t json_size = 0;
  const unsigned char *bin = nullptr;  // nullptr: none
  size_t bin_size = 0;
};

// A GLB's header, its JSON chunk and its BIN chunk (checked as tinygltf's
// LoadBinaryFromMemory does, and its header inside the file): "" with
// chunks set, else why the file is refused.
std::string ReadGlbChunks(const unsigned char *bytes, size_t size, Chunks *chunks) {
  if (size < 20) return "a truncated GLB (no header)";
  const uint32_t version = ReadU32(bytes + 4), length = ReadU32(bytes + 8);
  if (version != 2) return "a GLB of version " + std::to_string(version) + ", not glTF 2.0";
  if (length > size) return "a truncated GLB";
  if (length < 20)  // else length - 20 below wraps and the JSON chunk is read past the end
    return "a GLB whose header gives a length of " + std::to_string(length) +
           " bytes, shorter than its headers";
  const uint32_t json_length = ReadU32(bytes + 12), json_type = ReadU32(bytes + 16);
  if (json_type != kChunkJson || json_length > length - 20)
    return "a GLB whose first chunk is not its JSON";
  chunks->json = bytes + 20;
  chunks->json_size = json_length;
  const uint64_t json_end = 20ull + json_length;
  if (json_end == length) return "";  // no BIN chunk
  if (json_end + 12 > length) return "a GLB whose second chunk is cut short";
  const uint32_t chunk_length = ReadU32(bytes + json_end), chunk_type = ReadU32(bytes + json_end + 4);
  if (chunk_type != kChunkBin || chunk_length < 4 || chunk_length % 4 != 0 ||
      json_end + 8 + chunk_length > length)
    return "a GLB whose second chunk is not a BIN chunk of 4-byte words inside the file";
  chunks->bin = bytes + json_end + 8;
  chunks->bin_size = chunk_length;
  return "";
}

// The file's JSON as nlohmann reads it (for the writer and the VRM map),
// checked first on its bytes: the parsers (nlohmann's, then tinygltf's own
// pass, which recurses into extras and extensions) must never see JSON deep
// enough to exhaust the stack or wide enough to exhaust memory; then as
// glTF 2.0 of at most kMaxNodes nodes, with no extension intomo cannot
// keep. "" with doc set, else why the file is refused.
std::string ParseGltfJson(const Chunks &chunks, bool glb, json *doc) {
  if (chunks.json_size > kMaxJsonBytes)
    return "its JSON is larger than " + std::to_string(kMaxJsonBytes >> 20) +
           " MiB (buffers belong in a .glb's BIN chunk or a .bin, not in data: URIs)";
  const std::string shape = JsonShapeProblem(chunks.json, chunks.json_size);
  if (!shape.empty()) return shape;
  try {
    *doc = json::parse(chunks.json, chunks.json + chunks.json_size);
  } catch (const json::exception &) {
    return glb ? "its JSON chunk is not JSON" : "not glTF (neither a GLB nor JSON)";
  }
  json &d = *doc;
  if (!d.is_object()) return "not glTF (the JSON is not an object)";
  if (!d.contains("asset") || !d["asset"].is_object() || !d["asset"].contains("version") ||
      !d["asset"]["version"].is_string() ||
      d["asset"]["version"].get<std::string>().rfind("2.", 0) != 0)
    return "not glTF 2.0 (no asset.version 2.x)";
  if (d.contains("nodes") && d["nodes"].is_array() && d["nodes"].size() > kMaxNodes)
    return "more than " + std::to_string(kMaxNodes) + " nodes";
  return ExtensionProblem(d);
}

// Every external URI (buffers and images) must stay in the file's folder,
// as written and as tinygltf decodes it (%2e%2e/ is ../): "" with each
// remembered by what names it (decoded URI -> "image 2", for the messages
// of the file callbacks), else why the file is refused.
std::string ReadExternalUris(const json &doc, const char *base_dir,
                             std::map<std::string, std::string> *uri_owner) {
  for (const char *kind : {"buffers", "images"}) {
    if (!doc.contains(kind) || !doc[kind].is_array()) continue;
    const json &list = doc[kind];
    for (size_t i = 0; i < list.size(); i++) {
      const json &item = list[i];
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"].get<std::string>();
      const std::string owner =
          std::string(kind[0] == 'b' ? "buffer " : "image ") + std::to_string(i);
      if (tinygltf::IsDataURI(uri)) continue;
      if (uri.rfind("data:", 0) == 0)
        return owner + ": its data: URI is not base64 of a type glTF names (" +
               uri.substr(0, std::min<size_t>(uri.size(), 40)) + ")";
      if (!base_dir)
        return owner + " refers to an external file (" + uri +
               "), and a file in memory has no folder";
      const std::string decoded = UrlDecode(uri);
      if (!SafeRelative(uri) || !SafeRelative(decoded))
        return owner + ": its URI " + uri + " leaves the file's folder";
      if (decoded.find('\0') != std::string::npos)
        return owner + ": its URI " + uri + " decodes to a name with a NUL byte in it";
      uri_owner->emplace(decoded, owner);
    }
  }
  return "";
}

// The model as tinygltf reads it from the lean JSON (LeanForTinygltf), its
// external files through the callbacks above (within what the file's own
// size bytes leave of kMaxFileBytes), images not decoded; the buffers'
// bytes moved into document. "" or why the file is refused.
std::string LoadModel(const Chunks &chunks, bool glb, size_t size, const char *base_dir,
                      std::map<std::string, std::string> uri_owner, Document *document,
                      tinygltf::Model *model) {
  ReadContext ctx;
  ctx.base_dir = base_dir ? base_dir : "";
  ctx.uri_owner = std::move(uri_owner);
  ctx.bytes_left = kMaxFileBytes - size;
  ctx.document = document;
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageBytes, &ctx);
  tinygltf::FsCallbacks fs = {&FileExistsInFolder, &ExpandNothing, &ReadInFolder, &RefuseWrite,
                              &ctx};
  loader.SetFsCallbacks(fs);
  std::string error, warning, lean;
  const std::string lean_problem =
      LeanForTinygltf(document->doc, glb, chunks.bin, chunks.bin_size, &ctx, &lean);
  if (!lean_problem.empty()) return lean_problem;
  if (lean.size() > UINT_MAX) return "its JSON is larger than 4 GiB";
  const bool loaded = loader.LoadASCIIFromString(model, &error, &warning, lean.data(),
                                                 static_cast<unsigned int>(lean.size()),
                                                 ctx.base_dir);
  std::string().swap(lean);
  // An external file refused (missing, not a regular file, unreadable, out
  // of the folder, too large) refuses the character, buffer or image alike:
  // tinygltf only warns about an image it cannot load and keeps its URI,
  // which would leave the clip pointing at a file that is not beside it.
  if (!ctx.refused.empty()) return ctx.refused;
  if (!loaded) {
    std::string why = error;
    for (char &c : why)
      if (c == '\n' || c == '\r') c = ' ';
    while (!why.empty() && why.back() == ' ') why.pop_back();
    return "not a glTF file tinygltf can read" + (why.empty() ? "" : " (" + why + ")");
  }
  for (auto &buffer : model->buffers) document->buffers.push_back(std::move(buffer.data));
  return "";
}

// What the writer relies on and tinygltf does not check: every buffer view
// in a buffer. "" or why not.
std::string BufferViewProblem(const tinygltf::Model &model) {
  for (size_t i = 0; i < model.bufferViews.size(); i++) {
    const int buffer = model.bufferViews[i].buffer;
    if (buffer < 0 || static_cast<size_t>(buffer) >= model.buffers.size())
      return "buffer view " + std::to_string(i) + " names a buffer " + std::to_string(buffer) +
             " that does not exist";
  }
  return "";
}

// Every transform member as many numbers as glTF says (tinygltf keeps a
// short one, or drops one with a string in it, and the node would then be
// read at rest where players put it elsewhere). "" or why not.
std::string TransformMemberProblem(const json &doc) {
  if (!doc.contains("nodes") || !doc["nodes"].is_array()) return "";
  const json &nodes = doc["nodes"];
  static const struct {
    const char *member;
    size_t count;
  } kTransform[4] = {{"matrix", 16}, {"translation", 3}, {"rotation", 4}, {"scale", 3}};
  for (size_t i = 0; i < nodes.size(); i++) {
    if (!nodes[i].is_object()) continue;
    for (const auto &field : kTransform) {
      if (!nodes[i].contains(field.member)) continue;
      const json &value = nodes[i][field.member];
      bool numbers = value.is_array() && value.size() == field.count;
      for (size_t k = 0; numbers && k < field.count; k++) numbers = value[k].is_number();
      if (!numbers)
        return NodeLabel(doc, i) + " has a " + field.member + " that is not " +
               std::to_string(field.count) + " numbers";
    }
  }
  return "";
}

// The file's bytes as a model tinygltf has read (its JSON in document as
// well, its buffers moved there) and whose buffer views and transform
// members the rest can rely on: "" or why the file is refused.
std::string ReadModel(const unsigned char *bytes, size_t size, bool glb, const char *base_dir,
                      Document *document, tinygltf::Model *model) {
  Chunks chunks;
  chunks.json = bytes;
  chunks.json_size = size;
  std::string why = glb ? ReadGlbChunks(bytes, size, &chunks) : "";
  if (why.empty()) why = ParseGltfJson(chunks, glb, &document->doc);
  std::map<std::string, std::string> uri_owner;
  if (why.empty()) why = ReadExternalUris(document->doc, base_dir, &uri_owner);
  if (why.empty()) why = LoadModel(chunks, glb, size, base_dir, std::move(uri_owner), document, model);
  if (why.empty()) why = BufferViewProblem(*model);
  if (why.empty()) why = TransformMemberProblem(document->doc);
  return why;
}

// The nodes' tree and their rest: each node's parent (-1: a root), its
// local and world matrices (16 numbers a node), the rotation (4),
// translation (3) and scale (3) of its local transform, and whether a skin
// names it as a joint.
struct RestSkeleton {
  std::vector<long> parent;
  std::vector<double> local, world, rotation, translation, scaling;
  std::vector<int> joint;
};

// Each node's parent from the children lists: "" or why they do not make
// a tree (a child that does not exist, a node its own child, a node with
// two parents).
std::string ReadParents(const tinygltf::Model &model, std::vector<long> *parent) {
  const size_t n = model.nodes.size();
  parent->assign(n, -1);
  for (size_t i = 0; i < n; i++) {
    for (int child : model.nodes[i].children) {
      if (child < 0 || static_cast<size_t>(child) >= n)
        return "node " + std::to_string(i) + " has a child " + std::to_string(child) +
               " that does not exist";
      if (static_cast<size_t>(child) == i) return "node " + std::to_string(i) + " is its own child";
      if ((*parent)[child] != -1) return "node " + std::to_string(child) + " has two parents";
      (*parent)[child] = static_cast<long>(i);
    }
  }
  return "";
}

// A cycle: a walk up that comes back to a node of the same walk. A node
// whose walk reached a root is not walked again, so this is linear in the
// nodes (a chain of 100000 nodes walked from each took minutes). "" or the
// node that is its own ancestor.
std::string CycleProblem(const std::vector<long> &parent) {
  const size_t n = parent.size();
  std::vector<char> state(n, 0);  // 0 not seen, 1 on this walk, 2 reaches a root
  std::vector<size_t> walk;
  for (size_t i = 0; i < n; i++) {
    long at = static_cast<long>(i);
    while (at != -1 && state[at] == 0) {
      state[at] = 1;
      walk.push_back(static_cast<size_t>(at));
      at = parent[at];
    }
    if (at != -1 && state[at] == 1) return "node " + std::to_string(at) + " is its own ancestor";
    for (size_t k : walk) state[k] = 2;
    walk.clear();
  }
  return "";
}

// Why the numbers of node i's transform cannot be used, or "": each number
// checked where it comes from, so that a message names the node and the
// member rather than the world transform or the reach that it spoils
// further on; and its matrix one glTF allows.
std::string NodeNumbersProblem(const tinygltf::Node &node, const json &doc, size_t i) {
  static const char *const kMembers[3] = {"matrix", "translation", "scale"};
  const std::vector<double> *values[3] = {&node.matrix, &node.translation, &node.scale};
  for (int member = 0; member < 3; member++) {
    const long bad = OutOfRange(*values[member]);
    if (bad < 0) continue;
    const std::string what =
        member == 0 ? "its matrix has " + ShortNumber((*values[0])[bad]) + " at index " +
                          std::to_string(bad)
                    : std::string("its ") + kMembers[member] + " " + NumbersText(*values[member]);
    return NodeLabel(doc, i) + ": " + what + ", out of range (each number finite and within +-" +
           ShortNumber(kMaxTransformValue) + ")";
  }
  const std::string matrix_problem = MatrixProblem(node.matrix);
  if (!matrix_problem.empty()) return NodeLabel(doc, i) + ": " + matrix_problem;
  return "";
}

// Node i's local transform into rest: its matrix taken apart into a
// rotation, a translation and a scale, or its translation, rotation and
// scale made a matrix. "" or why not (a rotation that is no quaternion).
std::string ReadLocalTransform(const tinygltf::Node &node, size_t i, json *doc,
                               RestSkeleton *rest) {
  double *m = &rest->local[16 * i];
  if (node.matrix.size() == 16) {
    for (int k = 0; k < 16; k++) m[k] = node.matrix[k];
    RotationOf(m, &rest->rotation[4 * i], &rest->scaling[3 * i]);
    for (int k = 0; k < 3; k++) rest->translation[3 * i + k] = m[12 + k];
    return "";
  }
  double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
  if (node.translation.size() == 3)
    for (int k = 0; k < 3; k++) t[k] = node.translation[k];
  if (node.rotation.size() == 4) {
    for (int k = 0; k < 4; k++) q[k] = node.rotation[k];
    if (!NormaliseQuaternion(q))
      return NodeLabel(*doc, i) + ": its rotation " + NumbersText(node.rotation) +
             " is not a rotation (a quaternion must be finite and not zero)";
    // glTF says unit length; players use the numbers as they are (three.js
    // does not normalise, so [1e300, 0, 0, 1e300] scales the node by
    // 2e600). The clip gets the rotation intomo read, written back unit.
    if (std::fabs(Norm(node.rotation.data(), 4) - 1.0) > 1e-6)
      (*doc)["nodes"][i]["rotation"] = {q[0], q[1], q[2], q[3]};
  }
  if (node.scale.size() == 3)
    for (int k = 0; k < 3; k++) s[k] = node.scale[k];
  intomo_matrix_from_trs(t, q, s, m);
  std::memcpy(&rest->rotation[4 * i], q, sizeof q);
  std::memcpy(&rest->translation[3 * i], t, sizeof t);
  std::memcpy(&rest->scaling[3 * i], s, sizeof s);
  return "";
}

// World matrices, parents first (depth by walking up; n is bounded).
void WorldMatrices(RestSkeleton *rest) {
  const std::vector<long> &parent = rest->parent;
  const size_t n = parent.size();
  std::vector<int> done(n, 0);
  for (size_t i = 0; i < n; i++) {
    std::vector<size_t> chain;
    long at = static_cast<long>(i);
    while (at != -1 && !done[at]) {
      chain.push_back(static_cast<size_t>(at));
      at = parent[at];
    }
    for (size_t k = chain.size(); k-- > 0;) {
      const size_t node = chain[k];
      if (parent[node] == -1)
        std::memcpy(&rest->world[16 * node], &rest->local[16 * node], 16 * sizeof(double));
      else
        intomo_matrix_multiply(&rest->world[16 * parent[node]], &rest->local[16 * node],
                               &rest->world[16 * node]);
      done[node] = 1;
    }
  }
}

// Bounded local numbers can still multiply out of range down a chain:
// "", or the first node on the way down whose rest world transform leaves
// kMaxWorldValue named.
std::string WorldRangeProblem(const json &doc, const RestSkeleton &rest) {
  auto out_of_range = [&](size_t i) {
    for (int k = 0; k < 16; k++)
      if (!(std::fabs(rest.world[16 * i + k]) <= kMaxWorldValue)) return true;
    return false;
  };
  for (size_t i = 0; i < rest.parent.size(); i++)
    if (out_of_range(i) &&
        (rest.parent[i] == -1 || !out_of_range(static_cast<size_t>(rest.parent[i]))))
      return NodeLabel(doc, i) +
             ": its rest world transform is out of range (a number beyond +-" +
             ShortNumber(kMaxWorldValue) +
             ": the translations and scales of it and its parents multiply)";
  return "";
}

// The nodes' rest (each node's numbers checked, a rotation read not unit
// written back unit into doc) and which are a skin's joints: "" or why the
// file is refused.
std::string ReadRest(const tinygltf::Model &model, json *doc, RestSkeleton *rest) {
  const size_t n = model.nodes.size();
  rest->local.assign(16 * n, 0.0);
  rest->world.assign(16 * n, 0.0);
  rest->rotation.assign(4 * n, 0.0);
  rest->translation.assign(3 * n, 0.0);
  rest->scaling.assign(3 * n, 1.0);
  for (size_t i = 0; i < n; i++) {
    std::string why = NodeNumbersProblem(model.nodes[i], *doc, i);
    if (why.empty()) why = ReadLocalTransform(model.nodes[i], i, doc, rest);
    if (!why.empty()) return why;
  }
  if (!AllFinite(rest->local)) return "a node's transform is not finite";
  WorldMatrices(rest);
  const std::string range = WorldRangeProblem(*doc, *rest);
  if (!range.empty()) return range;
  rest->joint.assign(n, 0);
  for (const auto &skin : model.skins)
    for (int j : skin.joints) {
      if (j < 0 || static_cast<size_t>(j) >= n) return "a skin names a joint that does not exist";
      rest->joint[j] = 1;
    }
  return "";
}

// The character's nodes (out->nodes, std::free), each with its name, parent
// and rest, whether it is a joint, has a matrix or is animated.
intomo_status FillNodes(const tinygltf::Model &model, const RestSkeleton &rest,
                        const std::string &name, intomo_character *out, intomo_error *err) {
  const size_t n = model.nodes.size();
  out->nodes = static_cast<intomo_character_node *>(std::calloc(n, sizeof(intomo_character_node)));
  if (!out->nodes) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name.c_str());
  out->node_count = n;
  for (size_t i = 0; i < n; i++) {
    intomo_character_node &node = out->nodes[i];
    std::snprintf(node.name, sizeof node.name, "%s", model.nodes[i].name.c_str());
    node.parent = rest.parent[i];
    std::memcpy(node.world, &rest.world[16 * i], sizeof node.world);
    std::memcpy(node.local_rotation, &rest.rotation[4 * i], sizeof node.local_rotation);
    std::memcpy(node.translation, &rest.translation[3 * i], sizeof node.translation);
    std::memcpy(node.scale, &rest.scaling[3 * i], sizeof node.scale);
    node.is_joint = rest.joint[i];
    node.has_matrix = model.nodes[i].matrix.size() == 16;
  }
  for (const auto &animation : model.animations)
    for (const auto &channel : animation.channels)
      if (channel.target_node >= 0 && static_cast<size_t>(channel.target_node) < n)
        out->nodes[channel.target_node].animated = 1;
  return INTOMO_OK;
}

intomo_status Read(const unsigned char *bytes, size_t size, const std::string &name,
                   const char *base_dir, intomo_character *out, intomo_character_file_facts *facts,
                   intomo_error *err) {
  if (!bytes || size == 0) return Fail(err, INTOMO_ERR_CHARACTER, name, "the file is empty");
  if (size > kMaxFileBytes || size > UINT_MAX)
    return Fail(err, INTOMO_ERR_CHARACTER, name,
                "the file is larger than " + std::to_string(kMaxFileBytes >> 20) + " MiB");
  const bool glb = size >= 4 && ReadU32(bytes) == kGlbMagic;
  auto document = std::make_unique<Document>();
  tinygltf::Model model;
  RestSkeleton rest;
  std::string why = ReadModel(bytes, size, glb, base_dir, document.get(), &model);
  if (why.empty() && model.nodes.empty()) why = "it has no nodes, so no arm";
  if (why.empty()) why = ReadParents(model, &rest.parent);
  if (why.empty()) why = CycleProblem(rest.parent);
  if (why.empty()) why = ReadRest(model, &document->doc, &rest);
  if (!why.empty()) return Fail(err, INTOMO_ERR_CHARACTER, name, why);
  int vrm_version = 0;
  ReadVrmMap(document->doc, facts, &vrm_version);
  out->format = vrm_version == 2   ? INTOMO_CHARACTER_VRM1
                : vrm_version == 1 ? INTOMO_CHARACTER_VRM0
                : glb              ? INTOMO_CHARACTER_GLB
                                   : INTOMO_CHARACTER_GLTF;
  intomo_status status = FillNodes(model, rest, name, out, err);
  if (status == INTOMO_OK) status = ReadSurface(model, document->buffers, rest.world, name, out, err);
  if (status != INTOMO_OK) return status;
  out->skin_count = model.skins.size();
  out->animation_count = model.animations.size();
  out->mesh_count = model.meshes.size();
  out->document = document.release();
  return INTOMO_OK;
}

// --- writing --------------------------------------------------------------------

void Align(std::vector<unsigned char> *data, size_t alignment, unsigned char fill) {
  while (data->size() % alignment) data->push_back(fill);
}

size_t AppendBytes(std::vector<unsigned char> *bin, const void *bytes, size_t size) {
  Align(bin, 4, 0);
  const size_t offset = bin->size();
  const unsigned char *p = static_cast<const unsigned char *>(bytes);
  bin->insert(bin->end(), p, p + size);
  return offset;
}

json &ArrayMember(json *doc, const char *key) {
  if (!doc->contains(key) || !(*doc)[key].is_array()) (*doc)[key] = json::array();
  return (*doc)[key];
}

// A buffer view over bytes appended to bin.
size_t AddView(json *doc, std::vector<unsigned char> *bin, const void *bytes, size_t size,
               int target) {
  const size_t at = AppendBytes(bin, bytes, size);
  json view = {{"buffer", 0}, {"byteOffset", at}, {"byteLength", size}};
  if (target) view["target"] = target;
  json &views = ArrayMember(doc, "bufferViews");
  views.push_back(view);
  return views.size() - 1;
}

// A float accessor over values appended to bin, with min and max when
// bounded (positions and key times need them).
size_t AddFloatAccessor(json *doc, std::vector<unsigned char> *bin, const std::vector<float> &v,
                        int components, const char *type, int target, bool bounded) {
  const size_t view = AddView(doc, bin, v.data(), v.size() * sizeof(float), target);
  json accessor = {{"bufferView", view},
                   {"componentType", 5126},
                   {"count", v.size() / components},
                   {"type", type}};
  if (bounded) {
    std::vector<float> lo(components, 0.0f), hi(components, 0.0f);
    for (size_t i = 0; i < v.size(); i++) {
      const size_t c = i % components;
      if (i < static_cast<size_t>(components) || v[i] < lo[c]) lo[c] = v[i];
      if (i < static_cast<size_t>(components) || v[i] > hi[c]) hi[c] = v[i];
    }
    accessor["min"] = lo;
    accessor["max"] = hi;
  }
  json &accessors = ArrayMember(doc, "accessors");
  accessors.push_back(accessor);
  return accessors.size() - 1;
}

// The node's matrix as TRS members (an animated node may not use matrix).
void MatrixToTrs(json *node) {
  if (!node->contains("matrix")) return;
  const json &matrix = (*node)["matrix"];
  double m[16];
  for (int k = 0; k < 16; k++) m[k] = matrix.at(k).get<double>();
  double q[4], s[3];
  RotationOf(m, q, s);
  node->erase("matrix");
  (*node)["translation"] = {m[12], m[13], m[14]};
  (*node)["rotation"] = {q[0], q[1], q[2], q[3]};
  (*node)["scale"] = {s[0], s[1], s[2]};
}

// The scene the file shows (its "scene", else the first; made when absent).
json &ShownScene(json *doc) {
  json &scenes = ArrayMember(doc, "scenes");
  if (scenes.empty()) {
    scenes.push_back(json{{"nodes", json::array()}});
    (*doc)["scene"] = 0;
  }
  size_t scene = doc->contains("scene") && (*doc)["scene"].is_number_unsigned()
                     ? (*doc)["scene"].get<size_t>()
                     : 0;
  if (scene >= scenes.size()) scene = 0;
  json &shown = scenes[scene];
  if (!shown.is_object()) shown = json::object();
  if (!shown.contains("nodes") || !shown["nodes"].is_array()) shown["nodes"] = json::array();
  return shown;
}

// An accessor of count integer elements over bytes appended to bin
// (component_type 5123 unsigned short, 5125 unsigned int); its index.
size_t AddIntegerAccessor(json *doc, std::vector<unsigned char> *bin, const void *bytes,
                          size_t byte_count, int component_type, size_t count, const char *type,
                          int target) {
  const size_t view = AddView(doc, bin, bytes, byte_count, target);
  json &accessors = ArrayMember(doc, "accessors");
  accessors.push_back(
      {{"bufferView", view}, {"componentType", component_type}, {"count", count}, {"type", type}});
  return accessors.size() - 1;
}

// A description's mesh as one primitive: its positions, normals, joints
// and weights (a skinned mesh: each vertex wholly on its joint) and
// triangles (else a line strip), their accessors appended in that order.
json MeshPrimitive(json *doc, std::vector<unsigned char> *bin, const intomo_scene_mesh &mesh) {
  std::vector<float> position(mesh.position, mesh.position + 3 * mesh.vertex_count);
  json attributes = {{"POSITION", AddFloatAccessor(doc, bin, position, 3, "VEC3", 34962, true)}};
  if (mesh.normal) {
    std::vector<float> normal(mesh.normal, mesh.normal + 3 * mesh.vertex_count);
    attributes["NORMAL"] = AddFloatAccessor(doc, bin, normal, 3, "VEC3", 34962, false);
  }
  if (mesh.joint_of_vertex) {
    std::vector<uint16_t> joints(4 * mesh.vertex_count, 0);
    std::vector<float> weights(4 * mesh.vertex_count, 0.0f);
    for (size_t v = 0; v < mesh.vertex_count; v++) {
      joints[4 * v] = mesh.joint_of_vertex[v];
      weights[4 * v] = 1.0f;
    }
    attributes["JOINTS_0"] = AddIntegerAccessor(doc, bin, joints.data(), joints.size() * 2, 5123,
                                                mesh.vertex_count, "VEC4", 34962);
    attributes["WEIGHTS_0"] = AddFloatAccessor(doc, bin, weights, 4, "VEC4", 34962, false);
  }
  json primitive = {{"attributes", attributes}, {"mode", mesh.index ? 4 : 3}};
  if (mesh.index)
    primitive["indices"] = AddIntegerAccessor(doc, bin, mesh.index, mesh.index_count * 4, 5125,
                                              mesh.index_count, "SCALAR", 34963);
  return primitive;
}

// Appends a description's mesh and its own material; the mesh's index.
size_t AppendMesh(json *doc, std::vector<unsigned char> *bin, const intomo_scene_mesh &mesh) {
  json primitive = MeshPrimitive(doc, bin, mesh);
  json &materials = ArrayMember(doc, "materials");
  materials.push_back({{"name", mesh.name ? mesh.name : "intomo"},
                       {"pbrMetallicRoughness",
                        {{"baseColorFactor",
                          {mesh.colour[0], mesh.colour[1], mesh.colour[2], mesh.colour[3]}},
                         {"metallicFactor", 0.0},
                         {"roughnessFactor", 0.8}}}});
  primitive["material"] = materials.size() - 1;
  json &meshes = ArrayMember(doc, "meshes");
  meshes.push_back({{"name", mesh.name ? mesh.name : "intomo"},
                    {"primitives", json::array({primitive})}});
  return meshes.size() - 1;
}

// Appends a description's nodes (each with its rigid mesh, mesh_index
// mapping the description's meshes to the document's), each under its
// parent or at the root of the shown scene; their rest world matrices (16
// numbers a node) into world and the joints' indices in the description
// into joints. Returns the document index of the first.
size_t AppendNodes(json *doc, const intomo_scene_description *d,
                   const std::vector<size_t> &mesh_index, std::vector<double> *world,
                   std::vector<size_t> *joints) {
  json &nodes = ArrayMember(doc, "nodes");
  const size_t first = nodes.size();
  world->assign(16 * d->node_count, 0.0);
  for (size_t i = 0; i < d->node_count; i++) {
    const intomo_scene_node &n = d->nodes[i];
    json node = {{"name", n.name ? n.name : ""}};
    node["translation"] = {n.translation[0], n.translation[1], n.translation[2]};
    node["rotation"] = {n.rotation[0], n.rotation[1], n.rotation[2], n.rotation[3]};
    node["scale"] = {n.scale[0], n.scale[1], n.scale[2]};
    if (n.mesh >= 0 && static_cast<size_t>(n.mesh) < d->mesh_count &&
        n.mesh != d->skinned_mesh)
      node["mesh"] = mesh_index[n.mesh];
    nodes.push_back(node);
    double local[16];
    intomo_matrix_from_trs(n.translation, n.rotation, n.scale, local);
    if (n.parent >= 0) intomo_matrix_multiply(&(*world)[16 * n.parent], local, &(*world)[16 * i]);
    else std::memcpy(&(*world)[16 * i], local, sizeof local);
    if (n.joint) joints->push_back(i);
  }
  json &shown = ShownScene(doc);
  for (size_t i = 0; i < d->node_count; i++) {
    const long parent = d->nodes[i].parent;
    if (parent < 0) {
      shown["nodes"].push_back(first + i);
    } else {
      json &p = nodes[first + parent];
      if (!p.contains("children")) p["children"] = json::array();
      p["children"].push_back(first + i);
    }
  }
  return first;
}

// The inverse of each joint's rest world matrix (16 floats a joint), the
// rest rigid (a rotation and a uniform scale): the inverse by transpose.
std::vector<float> InverseBindMatrices(const std::vector<double> &world,
                                       const std::vector<size_t> &joints) {
  std::vector<float> inverse(16 * joints.size());
  for (size_t k = 0; k < joints.size(); k++) {
    const double *m = &world[16 * joints[k]];
    double r[9], s2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
    for (int c = 0; c < 3; c++)
      for (int row = 0; row < 3; row++) r[row * 3 + c] = m[c * 4 + row] / s2;
    double inv[16] = {r[0], r[3], r[6], 0, r[1], r[4], r[7], 0, r[2], r[5], r[8], 0, 0, 0, 0, 1};
    for (int row = 0; row < 3; row++)
      inv[12 + row] = -(inv[row] * m[12] + inv[4 + row] * m[13] + inv[8 + row] * m[14]);
    for (int e = 0; e < 16; e++) inverse[16 * k + e] = static_cast<float>(inv[e]);
  }
  return inverse;
}

// Appends a description's meshes and nodes to the document: each mesh with
// its own material, each node under its parent (an index in the
// description) or at the root of the shown scene. With a skinned mesh, its
// joints (the nodes marked joint, in order) make one skin whose inverse bind
// matrices are their rest, and the mesh goes on a root node of its own.
void AppendDescription(json *doc, std::vector<unsigned char> *bin,
                       const intomo_scene_description *d) {
  // room for every view (and its alignment) at once: the buffer is not
  // copied again each time it outgrows itself
  size_t bytes = 64 * d->node_count + 4;
  for (size_t m = 0; m < d->mesh_count; m++)
    bytes += d->meshes[m].vertex_count * (12 + 12 + 8 + 16) + 4 * d->meshes[m].index_count + 16;
  bin->reserve(bin->size() + bytes);
  ArrayMember(doc, "meshes");
  ArrayMember(doc, "materials");
  std::vector<size_t> mesh_index(d->mesh_count);
  for (size_t m = 0; m < d->mesh_count; m++) mesh_index[m] = AppendMesh(doc, bin, d->meshes[m]);
  std::vector<double> world;
  std::vector<size_t> joints;
  const size_t first = AppendNodes(doc, d, mesh_index, &world, &joints);
  if (d->skinned_mesh < 0 || static_cast<size_t>(d->skinned_mesh) >= d->mesh_count ||
      joints.empty())
    return;
  json skin = {{"joints", json::array()},
               {"inverseBindMatrices",
                AddFloatAccessor(doc, bin, InverseBindMatrices(world, joints), 16, "MAT4", 0, false)}};
  for (size_t j : joints) skin["joints"].push_back(first + j);
  json &skins = ArrayMember(doc, "skins");
  skins.push_back(skin);
  json body = {{"name", d->meshes[d->skinned_mesh].name ? d->meshes[d->skinned_mesh].name : "Body"},
               {"mesh", mesh_index[d->skinned_mesh]},
               {"skin", skins.size() - 1}};
  json &nodes = ArrayMember(doc, "nodes");
  nodes.push_back(body);
  ShownScene(doc)["nodes"].push_back(nodes.size() - 1);
}

// wanted, or wanted.1, wanted.2, ... the first that no animation of the
// file is named. The names are gathered once, so this is linear in the
// animations (50000 named Reach, Reach.1, ... took 70 s searched one by one).
std::string UniqueAnimationName(const json &doc, const std::string &wanted) {
  std::unordered_set<std::string> taken;
  if (doc.contains("animations") && doc["animations"].is_array())
    for (const json &a : doc["animations"])
      if (a.is_object() && a.contains("name") && a["name"].is_string())
        taken.insert(a["name"].get<std::string>());
  if (!taken.count(wanted)) return wanted;
  // At most taken.size() candidates can be taken: the loop ends by then.
  for (size_t k = 1;; k++) {
    std::string candidate = wanted + "." + std::to_string(k);
    if (!taken.count(candidate)) return candidate;
  }
}

const char *MimeOf(const std::vector<unsigned char> &bytes, const std::string &uri) {
  if (bytes.size() >= 4 && bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' && bytes[3] == 'G')
    return "image/png";
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF)
    return "image/jpeg";
  const size_t dot = uri.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : uri.substr(dot + 1);
  if (ext == "ktx2") return "image/ktx2";
  if (ext == "webp") return "image/webp";
  return "application/octet-stream";
}


// The document and its one buffer as a GLB, or as JSON naming bin_uri and
// the buffer in *bin_out.
intomo_status Serialise(json *doc, std::vector<unsigned char> &bin, intomo_gltf_format format,
                        const char *bin_uri, intomo_bytes *gltf, intomo_bytes *bin_out,
                        intomo_error *err) {
  Align(&bin, 4, 0);
  (*doc)["buffers"] = json::array();
  json buffer = {{"byteLength", bin.size()}};
  if (format == INTOMO_GLTF_TEXT) buffer["uri"] = bin_uri ? bin_uri : "clip.bin";
  (*doc)["buffers"].push_back(buffer);

  std::string text = doc->dump(format == INTOMO_GLTF_TEXT ? 2 : -1);
  // The file made in place: its header, the JSON and the BIN chunk copied
  // once into the one allocation the caller gets.
  size_t total = text.size() + 1;
  if (format == INTOMO_GLTF_BINARY) {
    while (text.size() % 4) text.push_back(' ');
    total = 12 + 8 + text.size() + 8 + bin.size();
    if (total > UINT32_MAX)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: the clip is over 4 GiB");
  } else {
    bin_out->data = static_cast<unsigned char *>(std::malloc(bin.size() ? bin.size() : 1));
    if (!bin_out->data) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
    std::memcpy(bin_out->data, bin.data(), bin.size());
    bin_out->size = bin.size();
  }
  unsigned char *out = static_cast<unsigned char *>(std::malloc(total));
  if (!out) {
    intomo_bytes_destroy(bin_out);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
  }
  size_t at = 0;
  const auto put = [&](const void *bytes, size_t n) {
    if (n) std::memcpy(out + at, bytes, n);
    at += n;
  };
  const auto put_u32 = [&](uint32_t v) {
    const unsigned char le[4] = {static_cast<unsigned char>(v), static_cast<unsigned char>(v >> 8),
                                 static_cast<unsigned char>(v >> 16),
                                 static_cast<unsigned char>(v >> 24)};
    put(le, 4);
  };
  if (format == INTOMO_GLTF_BINARY) {
    put_u32(kGlbMagic);
    put_u32(2);
    put_u32(static_cast<uint32_t>(total));
    put_u32(static_cast<uint32_t>(text.size()));
    put_u32(kChunkJson);
    put(text.data(), text.size());
    put_u32(static_cast<uint32_t>(bin.size()));
    put_u32(kChunkBin);
    put(bin.data(), bin.size());
  } else {
    put(text.data(), text.size());
    put("\n", 1);
  }
  gltf->data = out;
  gltf->size = at;
  return INTOMO_OK;
}


// The clip's channels: key times (the full set, and the first and last for
// held tracks), each track's values after the float cast (rotations unit
// and sign-continuous), one sampler and channel per track.
json AddAnimation(json *doc, std::vector<unsigned char> *bin, const intomo_character_clip *clip,
                  size_t node_count) {
  const size_t n = clip->key_count;
  std::vector<float> times(n);
  for (size_t i = 0; i < n; i++) times[i] = static_cast<float>(clip->key_time_s[i]);
  for (size_t i = 1; i < n; i++)
    if (!(times[i] > times[i - 1]))
      throw std::invalid_argument("key times are not strictly increasing after the float cast");
  const size_t all_times = AddFloatAccessor(doc, bin, times, 1, "SCALAR", 0, true);
  const std::vector<float> ends = {times.front(), times.back()};
  size_t end_times = static_cast<size_t>(-1);
  json animation = {{"samplers", json::array()}, {"channels", json::array()}};
  std::vector<std::vector<char>> used(3, std::vector<char>(node_count, 0));
  static const char *const kPath[3] = {"translation", "rotation", "scale"};
  json &nodes = (*doc)["nodes"];
  for (size_t t = 0; t < clip->track_count; t++) {
    const intomo_joint_track &track = clip->tracks[t];
    if (track.node >= node_count || track.path < INTOMO_TRACK_TRANSLATION ||
        track.path > INTOMO_TRACK_SCALE)
      throw std::invalid_argument("a track names no node of the file");
    if (used[track.path][track.node]) throw std::invalid_argument("two tracks on one channel");
    used[track.path][track.node] = 1;
    const int width = track.path == INTOMO_TRACK_ROTATION ? 4 : 3;
    const size_t count = track.values ? n : 2;
    std::vector<float> values(width * count);
    for (size_t i = 0; i < count; i++) {
      const double *v = track.values ? track.values + width * i : track.held;
      float *out = &values[width * i];
      if (width == 4) {
        // Normalised without overflow: divide by the largest component first.
        double big = 0.0;
        for (int k = 0; k < 4; k++) big = std::fmax(big, std::fabs(v[k]));
        double norm = 0.0;
        for (int k = 0; k < 4; k++) norm += (v[k] / big) * (v[k] / big);
        norm = big * std::sqrt(norm);
        if (!(norm > 0.0) || !std::isfinite(norm))
          throw std::invalid_argument("a rotation is not a rotation");
        for (int k = 0; k < 4; k++) out[k] = static_cast<float>(v[k] / norm);
        if (i > 0) {
          const float *p = out - 4;
          if (p[0] * out[0] + p[1] * out[1] + p[2] * out[2] + p[3] * out[3] < 0.0f)
            for (int k = 0; k < 4; k++) out[k] = -out[k];
        }
      } else {
        for (int k = 0; k < 3; k++) out[k] = static_cast<float>(v[k]);
      }
      for (int k = 0; k < width; k++)
        if (!std::isfinite(out[k])) throw std::invalid_argument("a key value is not finite");
    }
    if (!track.values && end_times == static_cast<size_t>(-1))
      end_times = AddFloatAccessor(doc, bin, ends, 1, "SCALAR", 0, true);
    const size_t output =
        AddFloatAccessor(doc, bin, values, width, width == 4 ? "VEC4" : "VEC3", 0, false);
    animation["samplers"].push_back({{"input", track.values ? all_times : end_times},
                                     {"output", output},
                                     {"interpolation", "LINEAR"}});
    animation["channels"].push_back({{"sampler", animation["samplers"].size() - 1},
                                     {"target", {{"node", track.node}, {"path", kPath[track.path]}}}});
    MatrixToTrs(&nodes[track.node]);
  }
  return animation;
}

// An animation buffer view may have no target: drop the ones AddView gave
// accessors that samplers use (times and outputs).
void UntargetAnimationViews(json *doc, const json &animation) {
  for (const json &sampler : animation["samplers"])
    for (const char *key : {"input", "output"}) {
      const size_t accessor = sampler[key].get<size_t>();
      const size_t view = (*doc)["accessors"][accessor]["bufferView"].get<size_t>();
      (*doc)["bufferViews"][view].erase("target");
    }
}

intomo_status Write(const intomo_character *c, const intomo_character_clip *clip,
                    intomo_gltf_format format, const char *bin_uri, intomo_bytes *gltf,
                    intomo_bytes *bin_out, intomo_bytes *glb_copy, char *name_out,
                    size_t name_size, intomo_error *err) {
  const Document *document = static_cast<const Document *>(c->document);
  json doc = document->doc;
  // Merge the buffers into one.
  std::vector<unsigned char> bin;
  std::vector<size_t> base(document->buffers.size());
  for (size_t i = 0; i < document->buffers.size(); i++) {
    Align(&bin, 8, 0);
    base[i] = bin.size();
    bin.insert(bin.end(), document->buffers[i].begin(), document->buffers[i].end());
  }
  if (doc.contains("bufferViews") && doc["bufferViews"].is_array()) {
    for (json &view : doc["bufferViews"]) {
      const size_t buffer = view.value("buffer", 0);
      if (buffer >= base.size())
        return intomo_error_set(err, INTOMO_ERR_CHARACTER,
                                "glTF: a buffer view names a buffer that does not exist");
      view["buffer"] = 0;
      view["byteOffset"] = base[buffer] + view.value("byteOffset", static_cast<size_t>(0));
    }
  } else {
    doc["bufferViews"] = json::array();
  }
  // Images from external files: embedded as buffer views.
  if (doc.contains("images") && doc["images"].is_array()) {
    for (size_t i = 0; i < doc["images"].size(); i++) {
      json &image = doc["images"][i];
      if (!image.is_object() || !image.contains("uri") || !image["uri"].is_string()) continue;
      const std::string uri = image["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;
      auto found = document->uri_images.find(static_cast<int>(i));
      if (found == document->uri_images.end()) continue;
      Align(&bin, 4, 0);
      json view = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", found->second.size()}};
      bin.insert(bin.end(), found->second.begin(), found->second.end());
      image.erase("uri");
      image["bufferView"] = doc["bufferViews"].size();
      image["mimeType"] = MimeOf(found->second, uri);
      doc["bufferViews"].push_back(view);
    }
  }
  const size_t node_count = doc.contains("nodes") && doc["nodes"].is_array() ? doc["nodes"].size() : 0;
  json animation;
  try {
    animation = AddAnimation(&doc, &bin, clip, node_count);
  } catch (const std::invalid_argument &e) {
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: %s", e.what());
  }
  UntargetAnimationViews(&doc, animation);
  animation["name"] = UniqueAnimationName(doc, clip->animation_name ? clip->animation_name : "Reach");
  if (clip->additions) AppendDescription(&doc, &bin, clip->additions);
  if (clip->extras_json) {
    try {
      animation["extras"] = json::parse(clip->extras_json);
    } catch (const json::exception &) {
      return intomo_error_set(err, INTOMO_ERR_INTERNAL, "glTF: the clip's extras are not JSON");
    }
  }
  if (name_out && name_size) std::snprintf(name_out, name_size, "%s",
                                           animation["name"].get<std::string>().c_str());
  ArrayMember(&doc, "animations").push_back(animation);
  intomo_status status = Serialise(&doc, bin, format, bin_uri, gltf, bin_out, err);
  if (status != INTOMO_OK || !glb_copy) return status;
  // The same document as one GLB as well (the preview page's).
  if (format == INTOMO_GLTF_TEXT) {
    intomo_bytes unused = {nullptr, 0};
    status = Serialise(&doc, bin, INTOMO_GLTF_BINARY, nullptr, glb_copy, &unused, err);
  } else {
    glb_copy->data = static_cast<unsigned char *>(std::malloc(gltf->size));
    if (!glb_copy->data) status = intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
    else {
      std::memcpy(glb_copy->data, gltf->data, gltf->size);
      glb_copy->size = gltf->size;
    }
  }
  if (status != INTOMO_OK) {
    intomo_bytes_destroy(gltf);
    intomo_bytes_destroy(bin_out);
  }
  return status;
}

// What a failed Read leaves in out freed (its document too, when it got
// that far), and out zeroed.
void ClearPartialRead(intomo_character *out) {
  std::free(out->nodes);
  std::free(out->surface);
  std::free(out->attached);
  intomo_character_document_destroy(out->document);
  std::memset(out, 0, sizeof *out);
}

}  // namespace

extern "C" intomo_status intomo_character_read(const unsigned char *bytes, size_t size,
                                               const char *name, const char *base_dir,
                                               intomo_character *out,
                                               intomo_character_file_facts *facts,
                                               intomo_error *err) {
  if (!out || !facts)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "character: no output given");
  std::memset(out, 0, sizeof *out);
  std::memset(facts, 0, sizeof *facts);
  const std::string label = name && *name ? name : "(character)";
  try {
    intomo_status status = Read(bytes, size, label, base_dir, out, facts, err);
    if (status != INTOMO_OK) {
      ClearPartialRead(out);
    }
    return status;
  } catch (const std::bad_alloc &) {
    ClearPartialRead(out);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", label.c_str());
  } catch (const std::exception &e) {
    ClearPartialRead(out);
    return intomo_error_set(err, INTOMO_ERR_CHARACTER, "%s: not a usable glTF file (%s)",
                            label.c_str(), e.what());
  } catch (...) {
    ClearPartialRead(out);
    return intomo_error_set(err, INTOMO_ERR_CHARACTER, "%s: not a usable glTF file", label.c_str());
  }
}

extern "C" void intomo_character_animation_name(const intomo_character *character,
                                                const char *wanted, char *out, size_t size) {
  if (!out || size == 0) return;
  out[0] = '\0';
  const std::string name = wanted && *wanted ? wanted : "Reach";
  try {
    const Document *document =
        character ? static_cast<const Document *>(character->document) : nullptr;
    const std::string unique = document ? UniqueAnimationName(document->doc, name) : name;
    std::snprintf(out, size, "%s", unique.c_str());
  } catch (...) {
    std::snprintf(out, size, "%s", name.c_str());
  }
}

extern "C" const char *intomo_character_node_full_name(const intomo_character *character,
                                                       size_t index) {
  if (!character || index >= character->node_count) return "";
  try {
    const Document *document = static_cast<const Document *>(character->document);
    if (document && document->doc.contains("nodes") && document->doc["nodes"].is_array() &&
        index < document->doc["nodes"].size()) {
      const json &node = document->doc["nodes"][index];
      if (node.is_object() && node.contains("name") && node["name"].is_string())
        return node["name"].get_ref<const std::string &>().c_str();
    }
  } catch (...) {
  }
  return character->nodes ? character->nodes[index].name : "";
}

extern "C" int intomo_character_preview_problem(const intomo_character *character, char *why,
                                                size_t size) {
  if (why && size) why[0] = '\0';
  if (!character || !character->document) return 0;
  try {
    const json &doc = static_cast<const Document *>(character->document)->doc;
    if (!doc.contains("extensionsRequired") || !doc["extensionsRequired"].is_array()) return 0;
    for (const json &e : doc["extensionsRequired"]) {
      if (!e.is_string()) continue;
      const std::string &name = e.get_ref<const std::string &>();
      const char *needs = name == "KHR_draco_mesh_compression" ? "a Draco decoder"
                          : name == "KHR_texture_basisu"       ? "a KTX2 (Basis) transcoder"
                                                               : nullptr;
      if (needs) {
        if (why && size)
          std::snprintf(why, size,
                        "it requires %s, which the preview page cannot show (it has no %s); "
                        "the clip itself keeps it",
                        name.c_str(), needs);
        return 1;
      }
    }
  } catch (...) {
  }
  return 0;
}

extern "C" void intomo_character_document_destroy(void *document) {
  delete static_cast<Document *>(document);
}

extern "C" intomo_status intomo_character_write(const intomo_character *character,
                                                const intomo_character_clip *clip,
                                                intomo_gltf_format format, const char *bin_uri,
                                                intomo_bytes *gltf, intomo_bytes *bin,
                                                intomo_bytes *glb_copy,
                                                char *animation_name_out,
                                                size_t animation_name_size, intomo_error *err) {
  if (!gltf || !bin)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no output buffers given");
  gltf->data = nullptr;
  gltf->size = 0;
  bin->data = nullptr;
  bin->size = 0;
  if (glb_copy) *glb_copy = intomo_bytes{nullptr, 0};
  if (!character || !character->document || !clip || clip->key_count < 2 || !clip->key_time_s ||
      (clip->track_count && !clip->tracks))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no character or no clip");
  try {
    return Write(character, clip, format, bin_uri, gltf, bin, glb_copy, animation_name_out,
                 animation_name_size, err);
  } catch (const std::bad_alloc &) {
    intomo_bytes_destroy(gltf);
    intomo_bytes_destroy(bin);
    intomo_bytes_destroy(glb_copy);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
  } catch (const std::exception &e) {
    intomo_bytes_destroy(gltf);
    intomo_bytes_destroy(bin);
    intomo_bytes_destroy(glb_copy);
    return intomo_error_set(err, INTOMO_ERR_CHARACTER, "glTF: the character's file: %s", e.what());
  } catch (...) {
    intomo_bytes_destroy(gltf);
    intomo_bytes_destroy(bin);
    intomo_bytes_destroy(glb_copy);
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "glTF: unexpected error");
  }
}

extern "C" intomo_status intomo_scene_build_glb(const intomo_scene_description *scene,
                                               intomo_bytes *glb, intomo_error *err) {
  if (!glb) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no output given");
  glb->data = nullptr;
  glb->size = 0;
  if (!scene || (scene->node_count && !scene->nodes) || (scene->mesh_count && !scene->meshes))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no scene to build");
  for (size_t i = 0; i < scene->node_count; i++)
    if (scene->nodes[i].parent >= static_cast<long>(i))
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "glTF: a node's parent must come before it");
  try {
    json doc = {{"asset", {{"version", "2.0"},
                           {"generator", scene->generator ? scene->generator : "intomo"}}},
                {"scene", 0},
                {"scenes", json::array({json{{"nodes", json::array()}}})}};
    std::vector<unsigned char> bin;
    AppendDescription(&doc, &bin, scene);
    intomo_bytes unused = {nullptr, 0};
    return Serialise(&doc, bin, INTOMO_GLTF_BINARY, nullptr, glb, &unused, err);
  } catch (const std::bad_alloc &) {
    intomo_bytes_destroy(glb);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
  } catch (const std::exception &e) {
    intomo_bytes_destroy(glb);
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "glTF: building the scene: %s", e.what());
  }
}
