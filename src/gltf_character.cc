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

#include "gltf_character.h"
#include "rotation.h"

#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>  // the shared library: no TINYGLTF_IMPLEMENTATION

namespace {

using json = nlohmann::json;

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
constexpr size_t kMaxNodes = 100000;
constexpr size_t kMaxFileBytes = 512u << 20;

// The file as read: its JSON and its buffers, and the bytes of images that
// came from URIs (to embed them on writing).
struct Document {
  json doc;
  std::vector<std::vector<unsigned char>> buffers;
  std::map<int, std::vector<unsigned char>> uri_images;
};

struct ReadContext {
  std::string base_dir;  // empty: no external files
  std::string name;
  std::string refused;   // why an external file was refused
  Document *document = nullptr;
};

uint32_t ReadU32(const unsigned char *p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}

void PutU32(std::vector<unsigned char> *out, uint32_t v) {
  for (int i = 0; i < 4; i++) out->push_back(static_cast<unsigned char>(v >> (8 * i)));
}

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

// The path tinygltf asks for, relative to the file's folder, when external
// files are allowed and it stays inside the folder; otherwise false, with
// ctx->refused saying why.
bool InFolder(ReadContext *ctx, const std::string &path, std::string *relative) {
  if (ctx->base_dir.empty()) {
    ctx->refused = "it refers to an external file (" + path + "), and a file in memory has no folder";
    return false;
  }
  *relative = path;
  const std::string prefix = ctx->base_dir + "/";
  if (relative->compare(0, prefix.size(), prefix) == 0) *relative = relative->substr(prefix.size());
  if (!SafeRelative(*relative)) {
    ctx->refused = "its URI " + *relative + " leaves the file's folder";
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
    ctx->refused = "its URI " + *relative + " leads out of the file's folder (a link)";
    return false;
  }
  return true;
}

bool FileExistsInFolder(const std::string &path, void *user) {
  std::string relative;
  if (!InFolder(static_cast<ReadContext *>(user), path, &relative)) return false;
  FILE *f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  std::fclose(f);
  return true;
}

std::string ExpandNothing(const std::string &path, void *) { return path; }

bool ReadInFolder(std::vector<unsigned char> *out, std::string *err, const std::string &path,
                  void *user) {
  auto *ctx = static_cast<ReadContext *>(user);
  std::string relative;
  if (!InFolder(ctx, path, &relative)) {
    if (err) *err = ctx->refused;
    return false;
  }
  FILE *f = std::fopen(path.c_str(), "rb");
  if (!f) {
    ctx->refused = "its external file " + relative + " cannot be read";
    if (err) *err = ctx->refused;
    return false;
  }
  out->clear();
  unsigned char block[65536];
  size_t n;
  while ((n = std::fread(block, 1, sizeof block, f)) > 0) {
    if (out->size() + n > kMaxFileBytes) {
      std::fclose(f);
      ctx->refused = "its external file " + relative + " is larger than 512 MiB";
      if (err) *err = ctx->refused;
      return false;
    }
    out->insert(out->end(), block, block + n);
  }
  std::fclose(f);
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

// --- matrices -----------------------------------------------------------------

void Multiply(const double a[16], const double b[16], double out[16]) {
  double r[16];
  for (int c = 0; c < 4; c++)
    for (int row = 0; row < 4; row++) {
      double s = 0.0;
      for (int k = 0; k < 4; k++) s += a[k * 4 + row] * b[c * 4 + k];
      r[c * 4 + row] = s;
    }
  std::memcpy(out, r, sizeof r);
}

void FromTrs(const double t[3], const double q[4], const double s[3], double m[16]) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w),     2 * (x * z - y * w),
                       2 * (x * y - z * w),     1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
                       2 * (x * z + y * w),     2 * (y * z - x * w),     1 - 2 * (x * x + y * y)};
  for (int c = 0; c < 3; c++) {
    for (int row = 0; row < 3; row++) m[c * 4 + row] = r[c * 3 + row] * s[c];
    m[c * 4 + 3] = 0.0;
  }
  m[12] = t[0];
  m[13] = t[1];
  m[14] = t[2];
  m[15] = 1.0;
}

// Quaternion (x y z w) of the rotation part of m (columns normalised; a
// negative determinant flips the third column).
void RotationOf(const double m[16], double q[4], double scale[3]) {
  double c[3][3];
  for (int k = 0; k < 3; k++) {
    double n = std::sqrt(m[k * 4] * m[k * 4] + m[k * 4 + 1] * m[k * 4 + 1] +
                         m[k * 4 + 2] * m[k * 4 + 2]);
    scale[k] = n;
    for (int r = 0; r < 3; r++) c[k][r] = n > 0.0 ? m[k * 4 + r] / n : (k == r ? 1.0 : 0.0);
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

bool AllFinite(const std::vector<double> &v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

// --- reading --------------------------------------------------------------------

intomo_status Fail(intomo_error *err, intomo_status status, const std::string &name,
                   const std::string &why) {
  return intomo_error_set(err, status, "%s: %s", name.c_str(), why.c_str());
}

// The VRM humanoid map: node indices of the arm bones.
void ReadVrmMap(const json &doc, intomo_character_file_facts *facts, int *version) {
  static const char *const kBones[2][3] = {{"rightUpperArm", "rightLowerArm", "rightHand"},
                                           {"leftUpperArm", "leftLowerArm", "leftHand"}};
  for (int s = 0; s < 2; s++)
    for (int b = 0; b < 3; b++) facts->vrm_arm[s][b] = -1;
  *version = 0;
  if (!doc.is_object() || !doc.contains("extensions") || !doc["extensions"].is_object()) return;
  const json &ext = doc["extensions"];
  if (ext.contains("VRMC_vrm") && ext["VRMC_vrm"].is_object()) {
    *version = 2;
    const json &vrm = ext["VRMC_vrm"];
    if (vrm.contains("humanoid") && vrm["humanoid"].is_object() &&
        vrm["humanoid"].contains("humanBones") && vrm["humanoid"]["humanBones"].is_object()) {
      const json &bones = vrm["humanoid"]["humanBones"];
      for (int s = 0; s < 2; s++)
        for (int b = 0; b < 3; b++) {
          if (!bones.contains(kBones[s][b])) continue;
          const json &bone = bones[kBones[s][b]];
          if (bone.is_object() && bone.contains("node") && bone["node"].is_number_integer())
            facts->vrm_arm[s][b] = bone["node"].get<long>();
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
        const std::string which = bone["bone"].get<std::string>();
        for (int s = 0; s < 2; s++)
          for (int b = 0; b < 3; b++)
            if (which == kBones[s][b]) facts->vrm_arm[s][b] = bone["node"].get<long>();
      }
    }
  }
}

intomo_status Read(const unsigned char *bytes, size_t size, const std::string &name,
                   const char *base_dir, intomo_character *out, intomo_character_file_facts *facts,
                   intomo_error *err) {
  if (!bytes || size == 0) return Fail(err, INTOMO_ERR_CHARACTER, name, "the file is empty");
  if (size > kMaxFileBytes || size > UINT_MAX)
    return Fail(err, INTOMO_ERR_CHARACTER, name, "the file is larger than 512 MiB");
  const bool glb = size >= 4 && ReadU32(bytes) == kGlbMagic;
  // The JSON, as nlohmann reads it, for the writer and the VRM map.
  auto document = std::make_unique<Document>();
  std::string json_text;
  if (glb) {
    if (size < 20) return Fail(err, INTOMO_ERR_CHARACTER, name, "a truncated GLB (no header)");
    const uint32_t version = ReadU32(bytes + 4), length = ReadU32(bytes + 8);
    if (version != 2)
      return Fail(err, INTOMO_ERR_CHARACTER, name, "a GLB of version " + std::to_string(version) +
                                                       ", not glTF 2.0");
    if (length > size) return Fail(err, INTOMO_ERR_CHARACTER, name, "a truncated GLB");
    if (length < 20)  // else length - 20 below wraps and the JSON chunk is read past the end
      return Fail(err, INTOMO_ERR_CHARACTER, name,
                  "a GLB whose header gives a length of " + std::to_string(length) +
                      " bytes, shorter than its headers");
    const uint32_t json_length = ReadU32(bytes + 12), json_type = ReadU32(bytes + 16);
    if (json_type != kChunkJson || json_length > length - 20)
      return Fail(err, INTOMO_ERR_CHARACTER, name, "a GLB whose first chunk is not its JSON");
    json_text.assign(reinterpret_cast<const char *>(bytes + 20), json_length);
  } else {
    json_text.assign(reinterpret_cast<const char *>(bytes), size);
  }
  try {
    document->doc = json::parse(json_text);
  } catch (const json::exception &) {
    return Fail(err, INTOMO_ERR_CHARACTER, name,
                glb ? "its JSON chunk is not JSON" : "not glTF (neither a GLB nor JSON)");
  }
  if (!document->doc.is_object())
    return Fail(err, INTOMO_ERR_CHARACTER, name, "not glTF (the JSON is not an object)");
  if (!document->doc.contains("asset") || !document->doc["asset"].is_object() ||
      !document->doc["asset"].contains("version") || !document->doc["asset"]["version"].is_string() ||
      document->doc["asset"]["version"].get<std::string>().rfind("2.", 0) != 0)
    return Fail(err, INTOMO_ERR_CHARACTER, name, "not glTF 2.0 (no asset.version 2.x)");
  if (document->doc.contains("nodes") && document->doc["nodes"].is_array() &&
      document->doc["nodes"].size() > kMaxNodes)
    return Fail(err, INTOMO_ERR_CHARACTER, name,
                "more than " + std::to_string(kMaxNodes) + " nodes");

  // Every external URI (buffers and images) must stay in the file's folder;
  // tinygltf would only warn about an image it cannot load, and keep its URI.
  for (const char *kind : {"buffers", "images"}) {
    const json &list = document->doc.contains(kind) ? document->doc[kind] : json();
    if (!list.is_array()) continue;
    for (const json &item : list) {
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;
      if (!base_dir)
        return Fail(err, INTOMO_ERR_CHARACTER, name,
                    "it refers to an external file (" + uri + "), and a file in memory has no folder");
      if (!SafeRelative(uri))
        return Fail(err, INTOMO_ERR_CHARACTER, name,
                    "its URI " + uri + " leaves the file's folder");
    }
  }
  ReadContext ctx;
  ctx.base_dir = base_dir ? base_dir : "";
  ctx.name = name;
  ctx.document = document.get();
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageBytes, &ctx);
  tinygltf::FsCallbacks fs = {&FileExistsInFolder, &ExpandNothing, &ReadInFolder, &RefuseWrite,
                              &ctx};
  loader.SetFsCallbacks(fs);
  tinygltf::Model model;
  std::string error, warning;
  const bool loaded =
      glb ? loader.LoadBinaryFromMemory(&model, &error, &warning, bytes,
                                        static_cast<unsigned int>(size), ctx.base_dir)
          : loader.LoadASCIIFromString(&model, &error, &warning,
                                       reinterpret_cast<const char *>(bytes),
                                       static_cast<unsigned int>(size), ctx.base_dir);
  if (!loaded) {
    std::string why = !ctx.refused.empty() ? ctx.refused : error;
    for (char &c : why)
      if (c == '\n' || c == '\r') c = ' ';
    while (!why.empty() && why.back() == ' ') why.pop_back();
    return Fail(err, INTOMO_ERR_CHARACTER, name,
                "not a glTF file tinygltf can read" + (why.empty() ? "" : " (" + why + ")"));
  }
  for (const auto &buffer : model.buffers) document->buffers.push_back(buffer.data);
  // What the writer relies on and tinygltf does not check: every buffer view
  // in a buffer, every matrix 16 numbers.
  for (size_t i = 0; i < model.bufferViews.size(); i++) {
    const int buffer = model.bufferViews[i].buffer;
    if (buffer < 0 || static_cast<size_t>(buffer) >= model.buffers.size())
      return Fail(err, INTOMO_ERR_CHARACTER, name,
                  "buffer view " + std::to_string(i) + " names a buffer " +
                      std::to_string(buffer) + " that does not exist");
  }
  if (document->doc.contains("nodes") && document->doc["nodes"].is_array()) {
    const json &nodes = document->doc["nodes"];
    for (size_t i = 0; i < nodes.size(); i++) {
      if (!nodes[i].is_object() || !nodes[i].contains("matrix")) continue;
      const json &matrix = nodes[i]["matrix"];
      bool numbers = matrix.is_array() && matrix.size() == 16;
      for (size_t k = 0; numbers && k < 16; k++) numbers = matrix[k].is_number();
      if (!numbers)
        return Fail(err, INTOMO_ERR_CHARACTER, name,
                    "node " + std::to_string(i) + " has a matrix that is not 16 numbers");
    }
  }

  const size_t n = model.nodes.size();
  if (n == 0) return Fail(err, INTOMO_ERR_CHARACTER, name, "it has no nodes, so no arm");
  std::vector<long> parent(n, -1);
  for (size_t i = 0; i < n; i++) {
    for (int child : model.nodes[i].children) {
      if (child < 0 || static_cast<size_t>(child) >= n)
        return Fail(err, INTOMO_ERR_CHARACTER, name,
                    "node " + std::to_string(i) + " has a child " + std::to_string(child) +
                        " that does not exist");
      if (static_cast<size_t>(child) == i)
        return Fail(err, INTOMO_ERR_CHARACTER, name,
                    "node " + std::to_string(i) + " is its own child");
      if (parent[child] != -1)
        return Fail(err, INTOMO_ERR_CHARACTER, name,
                    "node " + std::to_string(child) + " has two parents");
      parent[child] = static_cast<long>(i);
    }
  }
  // A cycle: a walk up that comes back to a node of the same walk. A node
  // whose walk reached a root is not walked again, so this is linear in the
  // nodes (a chain of 100000 nodes walked from each took minutes).
  {
    std::vector<char> state(n, 0);  // 0 not seen, 1 on this walk, 2 reaches a root
    std::vector<size_t> walk;
    for (size_t i = 0; i < n; i++) {
      long at = static_cast<long>(i);
      while (at != -1 && state[at] == 0) {
        state[at] = 1;
        walk.push_back(static_cast<size_t>(at));
        at = parent[at];
      }
      if (at != -1 && state[at] == 1)
        return Fail(err, INTOMO_ERR_CHARACTER, name,
                    "node " + std::to_string(at) + " is its own ancestor");
      for (size_t k : walk) state[k] = 2;
      walk.clear();
    }
  }
  std::vector<double> local(16 * n), world(16 * n);
  std::vector<double> rotation(4 * n);
  for (size_t i = 0; i < n; i++) {
    const tinygltf::Node &node = model.nodes[i];
    double *m = &local[16 * i];
    if (node.matrix.size() == 16) {
      for (int k = 0; k < 16; k++) m[k] = node.matrix[k];
      double scale[3];
      RotationOf(m, &rotation[4 * i], scale);
    } else {
      double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
      if (node.translation.size() == 3)
        for (int k = 0; k < 3; k++) t[k] = node.translation[k];
      if (node.rotation.size() == 4) {
        double norm = 0.0;
        for (int k = 0; k < 4; k++) norm += node.rotation[k] * node.rotation[k];
        norm = std::sqrt(norm);
        if (!(norm > 0.0))
          return Fail(err, INTOMO_ERR_CHARACTER, name,
                      "node " + std::to_string(i) + " has a zero rotation quaternion");
        for (int k = 0; k < 4; k++) q[k] = node.rotation[k] / norm;
      }
      if (node.scale.size() == 3)
        for (int k = 0; k < 3; k++) s[k] = node.scale[k];
      FromTrs(t, q, s, m);
      std::memcpy(&rotation[4 * i], q, sizeof q);
    }
  }
  if (!AllFinite(local))
    return Fail(err, INTOMO_ERR_CHARACTER, name, "a node's transform is not finite");
  // World matrices, parents first (depth by walking up; n is bounded).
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
      if (parent[node] == -1) std::memcpy(&world[16 * node], &local[16 * node], 16 * sizeof(double));
      else Multiply(&world[16 * parent[node]], &local[16 * node], &world[16 * node]);
      done[node] = 1;
    }
  }
  if (!AllFinite(world))
    return Fail(err, INTOMO_ERR_CHARACTER, name, "a node's world transform is not finite");
  std::vector<int> joint(n, 0);
  for (const auto &skin : model.skins)
    for (int j : skin.joints) {
      if (j < 0 || static_cast<size_t>(j) >= n)
        return Fail(err, INTOMO_ERR_CHARACTER, name, "a skin names a joint that does not exist");
      joint[j] = 1;
    }

  int vrm_version = 0;
  ReadVrmMap(document->doc, facts, &vrm_version);
  out->format = vrm_version == 2   ? INTOMO_CHARACTER_VRM1
                : vrm_version == 1 ? INTOMO_CHARACTER_VRM0
                : glb              ? INTOMO_CHARACTER_GLB
                                   : INTOMO_CHARACTER_GLTF;
  out->nodes = static_cast<intomo_character_node *>(std::calloc(n, sizeof(intomo_character_node)));
  if (!out->nodes) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", name.c_str());
  out->node_count = n;
  for (size_t i = 0; i < n; i++) {
    intomo_character_node &node = out->nodes[i];
    std::snprintf(node.name, sizeof node.name, "%s", model.nodes[i].name.c_str());
    node.parent = parent[i];
    std::memcpy(node.world, &world[16 * i], sizeof node.world);
    std::memcpy(node.local_rotation, &rotation[4 * i], sizeof node.local_rotation);
    node.is_joint = joint[i];
  }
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

size_t AppendFloats(std::vector<unsigned char> *bin, const std::vector<float> &values) {
  Align(bin, 4, 0);
  const size_t offset = bin->size();
  const unsigned char *p = reinterpret_cast<const unsigned char *>(values.data());
  bin->insert(bin->end(), p, p + values.size() * sizeof(float));
  return offset;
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

// A float accessor over values appended to bin, with min and max.
size_t AddFloatAccessor(json *doc, std::vector<unsigned char> *bin, const std::vector<float> &v,
                        int components, const char *type) {
  const size_t at = AppendFloats(bin, v);
  const size_t view = (*doc)["bufferViews"].size();
  (*doc)["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", at}, {"byteLength", 4 * v.size()}, {"target", 34962}});
  std::vector<float> lo(components, 0.0f), hi(components, 0.0f);
  for (size_t i = 0; i < v.size(); i++) {
    const size_t c = i % components;
    if (i < static_cast<size_t>(components) || v[i] < lo[c]) lo[c] = v[i];
    if (i < static_cast<size_t>(components) || v[i] > hi[c]) hi[c] = v[i];
  }
  if (!doc->contains("accessors") || !(*doc)["accessors"].is_array())
    (*doc)["accessors"] = json::array();
  const size_t accessor = (*doc)["accessors"].size();
  (*doc)["accessors"].push_back({{"bufferView", view},
                                 {"componentType", 5126},
                                 {"count", v.size() / components},
                                 {"type", type},
                                 {"min", lo},
                                 {"max", hi}});
  return accessor;
}

// The start, target and via-point markers (small octahedra) and the path (a
// line strip) as new root nodes of the scene, named "intomo ...".
void AddMarkers(json *doc, std::vector<unsigned char> *bin, const intomo_character_clip *clip) {
  const float r = static_cast<float>(clip->marker_radius_m);
  const std::vector<float> octahedron = {r, 0, 0, -r, 0, 0, 0, r, 0, 0, -r, 0, 0, 0, r, 0, 0, -r};
  static const uint16_t kFaces[24] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4,
                                      2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  Align(bin, 4, 0);
  const size_t index_at = bin->size();
  const unsigned char *p = reinterpret_cast<const unsigned char *>(kFaces);
  bin->insert(bin->end(), p, p + sizeof kFaces);
  const size_t index_view = (*doc)["bufferViews"].size();
  (*doc)["bufferViews"].push_back(
      {{"buffer", 0}, {"byteOffset", index_at}, {"byteLength", sizeof kFaces}, {"target", 34963}});
  const size_t positions = AddFloatAccessor(doc, bin, octahedron, 3, "VEC3");
  const size_t indices = (*doc)["accessors"].size();
  (*doc)["accessors"].push_back({{"bufferView", index_view},
                                 {"componentType", 5123},
                                 {"count", 24},
                                 {"type", "SCALAR"}});
  std::vector<float> path(3 * clip->key_count);
  for (size_t i = 0; i < path.size(); i++) path[i] = static_cast<float>(clip->path_m[i]);
  const size_t path_positions = AddFloatAccessor(doc, bin, path, 3, "VEC3");
  if (!doc->contains("materials") || !(*doc)["materials"].is_array())
    (*doc)["materials"] = json::array();
  const size_t material = (*doc)["materials"].size();
  (*doc)["materials"].push_back(
      {{"name", "intomo marker"},
       {"pbrMetallicRoughness",
        {{"baseColorFactor", {0.95, 0.45, 0.05, 1.0}}, {"metallicFactor", 0.0}}}});
  if (!doc->contains("meshes") || !(*doc)["meshes"].is_array()) (*doc)["meshes"] = json::array();
  const size_t marker_mesh = (*doc)["meshes"].size();
  (*doc)["meshes"].push_back(
      {{"name", "intomo marker"},
       {"primitives",
        {{{"attributes", {{"POSITION", positions}}}, {"indices", indices},
          {"material", material}, {"mode", 4}}}}});
  const size_t path_mesh = (*doc)["meshes"].size();
  (*doc)["meshes"].push_back(
      {{"name", "intomo path"},
       {"primitives",
        {{{"attributes", {{"POSITION", path_positions}}}, {"material", material}, {"mode", 3}}}}});
  if (!doc->contains("nodes") || !(*doc)["nodes"].is_array()) (*doc)["nodes"] = json::array();
  std::vector<size_t> added;
  auto add_node = [&](const std::string &name, size_t mesh, const double *at) {
    json node = {{"name", name}, {"mesh", mesh}};
    if (at) node["translation"] = {at[0], at[1], at[2]};
    added.push_back((*doc)["nodes"].size());
    (*doc)["nodes"].push_back(node);
  };
  add_node("intomo Start", marker_mesh, clip->start_m);
  add_node("intomo Target", marker_mesh, clip->target_m);
  for (size_t i = 0; i < clip->via_count; i++)
    add_node("intomo Via" + std::to_string(i), marker_mesh, clip->via_m + 3 * i);
  add_node("intomo Path", path_mesh, nullptr);
  // Into the scene the file shows (its "scene", else the first).
  if (!doc->contains("scenes") || !(*doc)["scenes"].is_array() || (*doc)["scenes"].empty()) {
    (*doc)["scenes"] = json::array({json{{"nodes", json::array()}}});
    (*doc)["scene"] = 0;
  }
  size_t scene = doc->contains("scene") && (*doc)["scene"].is_number_unsigned()
                     ? (*doc)["scene"].get<size_t>()
                     : 0;
  if (scene >= (*doc)["scenes"].size()) scene = 0;
  json &nodes = (*doc)["scenes"][scene]["nodes"];
  if (!nodes.is_array()) nodes = json::array();
  for (size_t n : added) nodes.push_back(n);
}

std::string UniqueAnimationName(const json &doc, const std::string &wanted) {
  auto taken = [&](const std::string &candidate) {
    if (!doc.contains("animations") || !doc["animations"].is_array()) return false;
    for (const json &a : doc["animations"])
      if (a.is_object() && a.contains("name") && a["name"].is_string() &&
          a["name"].get<std::string>() == candidate)
        return true;
    return false;
  };
  if (!taken(wanted)) return wanted;
  for (int k = 1;; k++) {
    const std::string candidate = wanted + "." + std::to_string(k);
    if (!taken(candidate)) return candidate;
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

intomo_status Write(const intomo_character *c, const intomo_character_clip *clip,
                    intomo_gltf_format format, const char *bin_uri, intomo_bytes *gltf,
                    intomo_bytes *bin_out, char *name_out, size_t name_size, intomo_error *err) {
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
  // The clip's data: times, then the two rotation tracks.
  const size_t n = clip->key_count;
  std::vector<float> times(n), upper(4 * n), fore(4 * n);
  for (size_t i = 0; i < n; i++) times[i] = static_cast<float>(clip->key_time_s[i]);
  for (size_t i = 0; i < n; i++) {
    for (int track = 0; track < 2; track++) {
      float *q = (track == 0 ? upper.data() : fore.data()) + 4 * i;
      double norm = 0.0;
      for (int k = 0; k < 4; k++) norm += clip->rotations[8 * i + 4 * track + k] *
                                          clip->rotations[8 * i + 4 * track + k];
      norm = std::sqrt(norm);
      for (int k = 0; k < 4; k++)
        q[k] = static_cast<float>(clip->rotations[8 * i + 4 * track + k] / norm);
      if (i > 0) {  // sign-continuous after the float cast
        const float *p = q - 4;
        if (p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3] < 0.0f)
          for (int k = 0; k < 4; k++) q[k] = -q[k];
      }
    }
  }
  for (size_t i = 1; i < n; i++)
    if (!(times[i] > times[i - 1]))
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "glTF: key times are not strictly increasing after the float cast");
  const size_t view0 = doc["bufferViews"].size();
  const size_t times_at = AppendFloats(&bin, times);
  doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", times_at}, {"byteLength", 4 * n}});
  const size_t upper_at = AppendFloats(&bin, upper);
  doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", upper_at}, {"byteLength", 16 * n}});
  const size_t fore_at = AppendFloats(&bin, fore);
  doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", fore_at}, {"byteLength", 16 * n}});
  if (!doc.contains("accessors") || !doc["accessors"].is_array()) doc["accessors"] = json::array();
  const size_t accessor0 = doc["accessors"].size();
  doc["accessors"].push_back({{"bufferView", view0},
                              {"componentType", 5126},
                              {"count", n},
                              {"type", "SCALAR"},
                              {"min", {times.front()}},
                              {"max", {times.back()}}});
  for (int track = 0; track < 2; track++)
    doc["accessors"].push_back({{"bufferView", view0 + 1 + track},
                                {"componentType", 5126},
                                {"count", n},
                                {"type", "VEC4"}});
  const size_t joints[2] = {c->upper_arm, c->forearm};
  json animation = {{"name", UniqueAnimationName(doc, clip->animation_name ? clip->animation_name
                                                                           : "Reach")},
                    {"samplers", json::array()},
                    {"channels", json::array()}};
  for (int track = 0; track < 2; track++) {
    animation["samplers"].push_back(
        {{"input", accessor0}, {"output", accessor0 + 1 + track}, {"interpolation", "LINEAR"}});
    animation["channels"].push_back(
        {{"sampler", track}, {"target", {{"node", joints[track]}, {"path", "rotation"}}}});
    MatrixToTrs(&doc["nodes"][joints[track]]);
  }
  if (clip->markers) AddMarkers(&doc, &bin, clip);
  if (clip->extras_json) {
    try {
      animation["extras"] = json::parse(clip->extras_json);
    } catch (const json::exception &) {
      return intomo_error_set(err, INTOMO_ERR_INTERNAL, "glTF: the clip's extras are not JSON");
    }
  }
  if (name_out && name_size) std::snprintf(name_out, name_size, "%s",
                                           animation["name"].get<std::string>().c_str());
  if (!doc.contains("animations") || !doc["animations"].is_array()) doc["animations"] = json::array();
  doc["animations"].push_back(animation);
  Align(&bin, 4, 0);
  doc["buffers"] = json::array();
  json buffer = {{"byteLength", bin.size()}};
  if (format == INTOMO_GLTF_TEXT) buffer["uri"] = bin_uri ? bin_uri : "clip.bin";
  doc["buffers"].push_back(buffer);

  std::string text = doc.dump(format == INTOMO_GLTF_TEXT ? 2 : -1);
  std::vector<unsigned char> out;
  if (format == INTOMO_GLTF_BINARY) {
    while (text.size() % 4) text.push_back(' ');
    const size_t total = 12 + 8 + text.size() + 8 + bin.size();
    if (total > UINT32_MAX)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: the clip is over 4 GiB");
    PutU32(&out, kGlbMagic);
    PutU32(&out, 2);
    PutU32(&out, static_cast<uint32_t>(total));
    PutU32(&out, static_cast<uint32_t>(text.size()));
    PutU32(&out, kChunkJson);
    out.insert(out.end(), text.begin(), text.end());
    PutU32(&out, static_cast<uint32_t>(bin.size()));
    PutU32(&out, kChunkBin);
    out.insert(out.end(), bin.begin(), bin.end());
  } else {
    text.push_back('\n');
    out.assign(text.begin(), text.end());
    bin_out->data = static_cast<unsigned char *>(std::malloc(bin.size() ? bin.size() : 1));
    if (!bin_out->data) return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
    std::memcpy(bin_out->data, bin.data(), bin.size());
    bin_out->size = bin.size();
  }
  gltf->data = static_cast<unsigned char *>(std::malloc(out.size()));
  if (!gltf->data) {
    intomo_bytes_destroy(bin_out);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
  }
  std::memcpy(gltf->data, out.data(), out.size());
  gltf->size = out.size();
  return INTOMO_OK;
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
      std::free(out->nodes);
      intomo_character_document_destroy(out->document);
      std::memset(out, 0, sizeof *out);
    }
    return status;
  } catch (const std::bad_alloc &) {
    std::free(out->nodes);
    std::memset(out, 0, sizeof *out);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", label.c_str());
  } catch (const std::exception &e) {
    std::free(out->nodes);
    std::memset(out, 0, sizeof *out);
    return intomo_error_set(err, INTOMO_ERR_CHARACTER, "%s: not a usable glTF file (%s)",
                            label.c_str(), e.what());
  } catch (...) {
    std::free(out->nodes);
    std::memset(out, 0, sizeof *out);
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

extern "C" void intomo_character_document_destroy(void *document) {
  delete static_cast<Document *>(document);
}

extern "C" intomo_status intomo_character_write(const intomo_character *character,
                                                const intomo_character_clip *clip,
                                                intomo_gltf_format format, const char *bin_uri,
                                                intomo_bytes *gltf, intomo_bytes *bin,
                                                char *animation_name_out,
                                                size_t animation_name_size, intomo_error *err) {
  if (!gltf || !bin)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no output buffers given");
  gltf->data = nullptr;
  gltf->size = 0;
  bin->data = nullptr;
  bin->size = 0;
  if (!character || !character->document || !clip || clip->key_count < 2 || !clip->key_time_s ||
      !clip->rotations)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: no character or no clip");
  if (character->upper_arm >= character->node_count || character->forearm >= character->node_count)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: the arm is not in the file");
  for (size_t i = 0; i < 8 * clip->key_count; i++)
    if (!std::isfinite(clip->rotations[i]))
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF: a rotation is not finite");
  try {
    return Write(character, clip, format, bin_uri, gltf, bin, animation_name_out,
                 animation_name_size, err);
  } catch (const std::bad_alloc &) {
    intomo_bytes_destroy(gltf);
    intomo_bytes_destroy(bin);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF: out of memory");
  } catch (const std::exception &e) {
    intomo_bytes_destroy(gltf);
    intomo_bytes_destroy(bin);
    return intomo_error_set(err, INTOMO_ERR_CHARACTER, "glTF: the character's file: %s", e.what());
  } catch (...) {
    intomo_bytes_destroy(gltf);
    intomo_bytes_destroy(bin);
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "glTF: unexpected error");
  }
}
