// intomo — the tinygltf bridge: builds the glTF 2.0 clip in memory.
//
// The scene (metres, +Y up, right-handed, the character faces +Z):
//   Hand      a sphere of radius 2 cm, translation animated by "Reach"
//   Target    an open cup (radius 4 cm, 9 cm high, with a bottom) standing
//             just beyond the target along the reach's level direction, so
//             the hand ends at its side (it grasps the cup, not enters it)
//   Start     a 1 cm marker at the start position
//   Path      a LINE_STRIP through the hand's key positions
//   Via0 ...  a 1 cm marker at each via-point
// One buffer; every view 4-byte aligned; accessor min/max computed from the
// float32 values stored. The fit report goes into the extras of the scene and
// of the animation (tinygltf 2.7 writes both; see notes/gltf.md). tinygltf
// serialises; its JSON is then patched (an empty via_time_s would be null)
// and repacked as a GLB, or dumped as .gltf text naming the .bin.
//
// Everything C++ stays behind intomo_gltf_write_memory, which validates its
// input and turns every exception into a status and a message.

#include "gltf_write.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <new>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>  // the shared library: no TINYGLTF_IMPLEMENTATION

#include "intomo/status.h"
#include "text.h"

namespace {

constexpr double kPi = 3.14159265358979323846;

constexpr double kHandRadiusM = 0.02;
constexpr double kMarkerRadiusM = 0.01;
constexpr double kCupOuterRadiusM = 0.04;
constexpr double kCupHeightM = 0.09;
constexpr double kCupWallM = 0.003;
constexpr double kCupBottomM = 0.004;
constexpr int kCupSegments = 24;
constexpr double kCupClearanceM = 0.005;  // between the palm and the cup's wall
constexpr double kUpperArmRadiusM = 0.045;
constexpr double kForearmRadiusM = 0.035;
constexpr double kLimbRadiusTaper = 0.8;  // a limb's far end, relative to its near end
constexpr int kLimbSegments = 16;
// A simple seated torso and head beside the arm: a box from the seat to the
// shoulders, centred on x = 0, and a sphere above it.
constexpr double kTorsoWidthM = 0.34, kTorsoDepthM = 0.22;
constexpr double kSeatHeightM = 0.50;
constexpr double kHeadRadiusM = 0.10;
constexpr double kPalmWidthM = 0.08, kPalmLengthM = 0.05, kPalmThicknessM = 0.025;

// GLB lengths are uint32; stay well inside them.
constexpr size_t kMaxBufferBytes = size_t(1) << 30;

constexpr uint32_t kGlbMagic = 0x46546C67u;     // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534Au;    // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942u;     // "BIN\0"

// ---------------------------------------------------------------------------
// Geometry: positions, unit normals, 16-bit triangle indices.

struct Geometry {
  std::vector<float> position;
  std::vector<float> normal;
  std::vector<uint16_t> index;

  uint16_t vertex(double x, double y, double z, double nx, double ny,
                  double nz) {
    const double n = std::sqrt(nx * nx + ny * ny + nz * nz);
    const size_t i = position.size() / 3;
    if (i > 0xFFFF) throw std::length_error("mesh has too many vertices");
    position.push_back(float(x));
    position.push_back(float(y));
    position.push_back(float(z));
    normal.push_back(float(nx / n));
    normal.push_back(float(ny / n));
    normal.push_back(float(nz / n));
    return uint16_t(i);
  }

  // Adds triangle (a, b, c), wound counter-clockwise as seen from the side
  // its vertex normals point to.
  void triangle(uint16_t a, uint16_t b, uint16_t c) {
    const float *pa = &position[3 * size_t(a)];
    const float *pb = &position[3 * size_t(b)];
    const float *pc = &position[3 * size_t(c)];
    const double u[3] = {double(pb[0]) - pa[0], double(pb[1]) - pa[1],
                         double(pb[2]) - pa[2]};
    const double v[3] = {double(pc[0]) - pa[0], double(pc[1]) - pa[1],
                         double(pc[2]) - pa[2]};
    const double cross[3] = {u[1] * v[2] - u[2] * v[1],
                             u[2] * v[0] - u[0] * v[2],
                             u[0] * v[1] - u[1] * v[0]};
    double dot = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double n = double(normal[3 * size_t(a) + size_t(k)]) +
                       normal[3 * size_t(b) + size_t(k)] +
                       normal[3 * size_t(c) + size_t(k)];
      dot += cross[k] * n;
    }
    index.push_back(a);
    if (dot >= 0.0) {
      index.push_back(b);
      index.push_back(c);
    } else {
      index.push_back(c);
      index.push_back(b);
    }
  }
};

// A UV sphere: one vertex per pole, so no triangle is degenerate.
Geometry make_sphere(double radius, int rings, int segments) {
  Geometry g;
  const uint16_t top = g.vertex(0.0, radius, 0.0, 0.0, 1.0, 0.0);
  std::vector<uint16_t> ring_start;
  for (int i = 1; i < rings; ++i) {
    const double phi = kPi * double(i) / double(rings);
    ring_start.push_back(uint16_t(g.position.size() / 3));
    for (int j = 0; j < segments; ++j) {
      const double theta = 2.0 * kPi * double(j) / double(segments);
      const double nx = std::sin(phi) * std::cos(theta);
      const double ny = std::cos(phi);
      const double nz = std::sin(phi) * std::sin(theta);
      g.vertex(radius * nx, radius * ny, radius * nz, nx, ny, nz);
    }
  }
  const uint16_t bottom = g.vertex(0.0, -radius, 0.0, 0.0, -1.0, 0.0);
  auto at = [&](size_t ring, int j) {
    return uint16_t(ring_start[ring] + uint16_t(j % segments));
  };
  for (int j = 0; j < segments; ++j) g.triangle(top, at(0, j), at(0, j + 1));
  for (size_t r = 0; r + 1 < ring_start.size(); ++r) {
    for (int j = 0; j < segments; ++j) {
      g.triangle(at(r, j), at(r + 1, j), at(r + 1, j + 1));
      g.triangle(at(r, j), at(r + 1, j + 1), at(r, j + 1));
    }
  }
  const size_t last = ring_start.size() - 1;
  for (int j = 0; j < segments; ++j)
    g.triangle(bottom, at(last, j + 1), at(last, j));
  return g;
}

// A limb: a tapered cylinder from y = 0 (radius r0) down to y = -length
// (radius r1), capped at both ends, so that it hangs from its joint.
Geometry make_limb(double r0, double r1, double length) {
  Geometry g;
  const int n = kLimbSegments;
  const double slope = (r0 - r1) / length;  // outward normal's y component, unnormalised
  for (int j = 0; j <= n; ++j) {
    const double theta = 2.0 * kPi * double(j) / double(n);
    const double c = std::cos(theta), s = std::sin(theta);
    g.vertex(r0 * c, 0.0, r0 * s, c, slope, s);
    g.vertex(r1 * c, -length, r1 * s, c, slope, s);
  }
  for (int j = 0; j < n; ++j) {
    const uint16_t a = uint16_t(2 * j), b = uint16_t(2 * j + 1);
    const uint16_t c = uint16_t(2 * j + 2), d = uint16_t(2 * j + 3);
    g.triangle(a, b, d);
    g.triangle(a, d, c);
  }
  for (int end = 0; end < 2; ++end) {
    const double y = end ? -length : 0.0, r = end ? r1 : r0, ny = end ? -1.0 : 1.0;
    const uint16_t centre = g.vertex(0.0, y, 0.0, 0.0, ny, 0.0);
    const uint16_t first = uint16_t(g.position.size() / 3);
    for (int j = 0; j < n; ++j) {
      const double theta = 2.0 * kPi * double(j) / double(n);
      g.vertex(r * std::cos(theta), y, r * std::sin(theta), 0.0, ny, 0.0);
    }
    for (int j = 0; j < n; ++j)
      g.triangle(centre, uint16_t(first + j), uint16_t(first + (j + 1) % n));
  }
  return g;
}

// An axis-aligned box centred on the origin, one normal per face.
Geometry make_box(double sx, double sy, double sz) {
  Geometry g;
  const double h[3] = {0.5 * sx, 0.5 * sy, 0.5 * sz};
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      uint16_t corner[4];
      for (int k = 0; k < 4; ++k) {
        double p[3], n[3] = {0.0, 0.0, 0.0};
        p[axis] = sign * h[axis];
        p[u] = (k == 1 || k == 2 ? 1 : -1) * h[u];
        p[v] = (k >= 2 ? 1 : -1) * h[v];
        n[axis] = sign;
        corner[k] = g.vertex(p[0], p[1], p[2], n[0], n[1], n[2]);
      }
      g.triangle(corner[0], corner[1], corner[2]);
      g.triangle(corner[0], corner[2], corner[3]);
    }
  }
  return g;
}

// An open cup centred on the origin: outer and inner walls, a rim, and a
// bottom with an outer (downward) and an inner (upward) face.
Geometry make_cup() {
  Geometry g;
  const int n = kCupSegments;
  const double R = kCupOuterRadiusM;
  const double r = kCupOuterRadiusM - kCupWallM;
  const double y_top = 0.5 * kCupHeightM;
  const double y_bottom = -0.5 * kCupHeightM;
  const double y_floor = y_bottom + kCupBottomM;
  std::vector<double> c(static_cast<size_t>(n)), s(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    const double theta = 2.0 * kPi * double(j) / double(n);
    c[size_t(j)] = std::cos(theta);
    s[size_t(j)] = std::sin(theta);
  }
  auto ring = [&](double radius, double y, double nx_scale, double ny) {
    const uint16_t first = uint16_t(g.position.size() / 3);
    for (int j = 0; j < n; ++j)
      g.vertex(radius * c[size_t(j)], y, radius * s[size_t(j)],
               nx_scale * c[size_t(j)], ny, nx_scale * s[size_t(j)]);
    return first;
  };
  auto band = [&](uint16_t lower, uint16_t upper) {
    for (int j = 0; j < n; ++j) {
      const uint16_t a = uint16_t(lower + j), b = uint16_t(lower + (j + 1) % n);
      const uint16_t d = uint16_t(upper + j), e = uint16_t(upper + (j + 1) % n);
      g.triangle(a, b, e);
      g.triangle(a, e, d);
    }
  };
  auto disc = [&](double radius, double y, double ny) {
    const uint16_t centre = g.vertex(0.0, y, 0.0, 0.0, ny, 0.0);
    const uint16_t first = ring(radius, y, 0.0, ny);
    for (int j = 0; j < n; ++j)
      g.triangle(centre, uint16_t(first + j), uint16_t(first + (j + 1) % n));
  };
  band(ring(R, y_bottom, 1.0, 0.0), ring(R, y_top, 1.0, 0.0));   // outer wall
  band(ring(r, y_floor, -1.0, 0.0), ring(r, y_top, -1.0, 0.0));  // inner wall
  band(ring(r, y_top, 0.0, 1.0), ring(R, y_top, 0.0, 1.0));      // rim
  disc(R, y_bottom, -1.0);                                        // underside
  disc(r, y_floor, 1.0);                                          // floor
  return g;
}

// ---------------------------------------------------------------------------
// Model building.

struct Builder {
  tinygltf::Model model;

  Builder() { model.buffers.emplace_back(); }

  std::vector<unsigned char> &data() { return model.buffers[0].data; }

  int add_view(const void *bytes, size_t size, int target) {
    std::vector<unsigned char> &d = data();
    if (size > kMaxBufferBytes - 3 || d.size() > kMaxBufferBytes - 3 - size)
      throw std::length_error("glTF buffer too large");
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = d.size();
    view.byteLength = size;
    view.target = target;  // 0 (not written) for animation data
    const unsigned char *p = static_cast<const unsigned char *>(bytes);
    d.insert(d.end(), p, p + size);
    while (d.size() % 4 != 0) d.push_back(0);
    model.bufferViews.push_back(view);
    return int(model.bufferViews.size() - 1);
  }

  // A float accessor of `components` per element (1 SCALAR, 3 VEC3), with
  // min/max from the stored float32 values.
  int add_float_accessor(const std::vector<float> &values, int components,
                         int target, const std::string &name) {
    const size_t count = values.size() / size_t(components);
    tinygltf::Accessor a;
    a.bufferView = add_view(values.data(), values.size() * sizeof(float), target);
    a.byteOffset = 0;
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = count;
    a.type = components == 1   ? TINYGLTF_TYPE_SCALAR
             : components == 4 ? TINYGLTF_TYPE_VEC4
                               : TINYGLTF_TYPE_VEC3;
    a.name = name;
    a.minValues.assign(size_t(components), std::numeric_limits<double>::infinity());
    a.maxValues.assign(size_t(components), -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < count; ++i) {
      for (size_t k = 0; k < size_t(components); ++k) {
        const double v = double(values[i * size_t(components) + k]);
        if (v < a.minValues[k]) a.minValues[k] = v;
        if (v > a.maxValues[k]) a.maxValues[k] = v;
      }
    }
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  }

  int add_index_accessor(const std::vector<uint16_t> &values,
                         const std::string &name) {
    tinygltf::Accessor a;
    a.bufferView = add_view(values.data(), values.size() * sizeof(uint16_t),
                            TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    a.byteOffset = 0;
    a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    a.count = values.size();
    a.type = TINYGLTF_TYPE_SCALAR;
    a.name = name;
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  }

  int add_material(const std::string &name, double r, double g, double b,
                   double metallic, double roughness) {
    tinygltf::Material m;
    m.name = name;
    m.pbrMetallicRoughness.baseColorFactor = {r, g, b, 1.0};
    m.pbrMetallicRoughness.metallicFactor = metallic;
    m.pbrMetallicRoughness.roughnessFactor = roughness;
    model.materials.push_back(m);
    return int(model.materials.size() - 1);
  }

  struct MeshAccessors {
    int position, normal, index;
  };

  MeshAccessors add_geometry(const Geometry &g, const std::string &name) {
    MeshAccessors m;
    m.position = add_float_accessor(g.position, 3, TINYGLTF_TARGET_ARRAY_BUFFER,
                                    name + " positions");
    m.normal = add_float_accessor(g.normal, 3, TINYGLTF_TARGET_ARRAY_BUFFER,
                                  name + " normals");
    m.index = add_index_accessor(g.index, name + " indices");
    return m;
  }

  int add_triangle_mesh(const std::string &name, const MeshAccessors &acc,
                        int material) {
    tinygltf::Primitive p;
    p.attributes["POSITION"] = acc.position;
    p.attributes["NORMAL"] = acc.normal;
    p.indices = acc.index;
    p.material = material;
    p.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = name;
    mesh.primitives.push_back(p);
    model.meshes.push_back(mesh);
    return int(model.meshes.size() - 1);
  }

  // A node; a scene root when parent < 0, else the parent's child.
  int add_node(const std::string &name, int mesh,
               const std::vector<double> &translation, int parent = -1) {
    tinygltf::Node node;
    node.name = name;
    node.mesh = mesh;
    node.translation = translation;
    model.nodes.push_back(node);
    const int index = int(model.nodes.size() - 1);
    if (parent < 0)
      model.scenes[0].nodes.push_back(index);
    else
      model.nodes[size_t(parent)].children.push_back(index);
    return index;
  }

  // Adds a LINEAR channel animating node's path ("translation", "rotation")
  // with the given key times accessor and values.
  void add_channel(tinygltf::Animation *animation, int node, const std::string &path,
                   int input, const std::vector<float> &values, int components,
                   const std::string &name) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = add_float_accessor(values, components, 0, name);
    sampler.interpolation = "LINEAR";
    animation->samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = int(animation->samplers.size() - 1);
    channel.target_node = node;
    channel.target_path = path;
    animation->channels.push_back(channel);
  }
};

// Replaces bytes that are not well-formed UTF-8 with U+FFFD, so that the JSON
// writer (which throws on invalid UTF-8) accepts any file name.
std::string sanitize_utf8(const char *text) {
  std::string out;
  const unsigned char *s = reinterpret_cast<const unsigned char *>(text);
  const size_t n = std::strlen(text);
  for (size_t i = 0; i < n;) {
    const size_t len = intomo_utf8_sequence_length(s + i, n - i);
    if (len > 0) {
      out.append(text + i, len);
      i += len;
    } else {
      out.append("\xEF\xBF\xBD");
      i += 1;
    }
  }
  return out;
}

// A file name as a relative URI reference: RFC 3986 unreserved characters
// and '/' are kept, every other byte is percent-encoded.
std::string uri_encode(const char *name) {
  static const char hex[] = "0123456789ABCDEF";
  std::string out;
  for (const unsigned char *p = reinterpret_cast<const unsigned char *>(name);
       *p; ++p) {
    const unsigned char c = *p;
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
        (c >= '0' && c <= '9') || c == '-' || c == '.' || c == '_' ||
        c == '~' || c == '/') {
      out.push_back(char(c));
    } else {
      out.push_back('%');
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
    }
  }
  return out;
}

bool all_finite(const double *v, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

uint32_t read_u32(const std::string &s, size_t at) {
  const unsigned char *p = reinterpret_cast<const unsigned char *>(s.data()) + at;
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) |
         (uint32_t(p[3]) << 24);
}

void copy_out(const void *bytes, size_t size, intomo_bytes *out) {
  unsigned char *p = static_cast<unsigned char *>(std::malloc(size ? size : 1));
  if (!p) throw std::bad_alloc();
  if (size) std::memcpy(p, bytes, size);
  out->data = p;
  out->size = size;
}

intomo_status check_scene(const intomo_gltf_scene *scene, intomo_error *err) {
  if (!scene)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "glTF export: no scene");
  if (scene->key_count < 2)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: %zu keys, at least 2 needed",
                            scene->key_count);
  if (scene->key_count > kMaxBufferBytes / 64)
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY,
                            "glTF export: %zu keys is too many", scene->key_count);
  if (!scene->key_time_s || !scene->hand_position_m)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: no key times or hand positions");
  if (!scene->intomo_version)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: no library version");
  if (scene->via_count > 0 && (!scene->via_time_s || !scene->via_position_m))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: %zu via-points but no times or positions",
                            scene->via_count);
  if (scene->via_count > 100000)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: %zu via-points is too many",
                            scene->via_count);
  const size_t n = scene->key_count;
  if (!all_finite(scene->key_time_s, n) ||
      !all_finite(scene->hand_position_m, 3 * n))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: a key time or hand position is not finite");
  if (!all_finite(scene->start_m, 3) || !all_finite(scene->target_m, 3))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: the start or target is not finite");
  if (scene->via_count > 0 &&
      (!all_finite(scene->via_time_s, scene->via_count) ||
       !all_finite(scene->via_position_m, 3 * scene->via_count)))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: a via-point time or position is not finite");
  if (scene->key_time_s[0] != 0.0)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: the first key time is %g s, not 0",
                            scene->key_time_s[0]);
  for (size_t i = 1; i < n; ++i) {
    if (!(float(scene->key_time_s[i]) > float(scene->key_time_s[i - 1])))
      return intomo_error_set(
          err, INTOMO_ERR_INVALID_ARGUMENT,
          "glTF export: key times %zu and %zu (%.9g s, %.9g s) do not strictly "
          "increase as float32",
          i - 1, i, scene->key_time_s[i - 1], scene->key_time_s[i]);
  }
  for (size_t i = 0; i < 3 * n; ++i) {
    if (std::fabs(scene->hand_position_m[i]) > 3.0e38)
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "glTF export: a hand position overflows float32");
  }
  if (scene->has_arm) {
    if (!scene->shoulder_rotation || !scene->elbow_rotation ||
        !all_finite(scene->shoulder_rotation, 4 * n) || !all_finite(scene->elbow_rotation, 4 * n) ||
        !all_finite(scene->shoulder_m, 3) || !(scene->upper_arm_m > 0.0) ||
        !(scene->forearm_m > 0.0) || !std::isfinite(scene->upper_arm_m + scene->forearm_m))
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "glTF export: the arm's joints or rotations are missing or not "
                              "finite");
    for (size_t i = 0; i < 2 * n; ++i) {
      const double *q = (i < n ? scene->shoulder_rotation : scene->elbow_rotation) + 4 * (i % n);
      const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (!(std::fabs(norm - 1.0) < 1e-6))
        return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                                "glTF export: an arm rotation is not a unit quaternion");
    }
  }
  return INTOMO_OK;
}

// The fit report and via-point times, for the extras. Non-finite numbers
// (an undefined R², say) are left out rather than written as null.
tinygltf::Value report_extras(const intomo_gltf_scene *scene) {
  tinygltf::Value::Object o;
  o["intomo_version"] = tinygltf::Value(sanitize_utf8(scene->intomo_version));
  if (scene->input_name)
    o["input_name"] = tinygltf::Value(sanitize_utf8(scene->input_name));
  const struct {
    const char *key;
    double value;
  } numbers[] = {
      {"duration_s", scene->duration_s},
      {"r_squared", scene->r_squared},
      {"k_m_per_s", scene->k_m_per_s},
      {"peak_speed_m_per_s", scene->peak_speed_m_per_s},
      {"end_point_error_m", scene->end_point_error_m},
      {"fps", scene->fps},
      {"frame_start", 0.0},
      {"frame_end", scene->duration_s * scene->fps},
  };
  for (const auto &number : numbers)
    if (std::isfinite(number.value)) o[number.key] = tinygltf::Value(number.value);
  tinygltf::Value::Array via;
  for (size_t i = 0; i < scene->via_count; ++i)
    via.emplace_back(scene->via_time_s[i]);
  o["via_time_s"] = tinygltf::Value(std::move(via));
  return tinygltf::Value(std::move(o));
}

// Rotations as float32 quaternions, renormalised after the cast (validators
// check unit length on the stored values) and sign-continuous.
std::vector<float> unit_quaternions(const double *q, size_t count) {
  std::vector<float> out(4 * count);
  for (size_t i = 0; i < count; ++i) {
    double sum = 0.0;
    for (size_t k = 0; k < 4; ++k) sum += q[4 * i + k] * q[4 * i + k];
    double scale = 1.0 / std::sqrt(sum);
    if (i > 0) {
      double dot = 0.0;
      for (size_t k = 0; k < 4; ++k) dot += q[4 * i + k] * double(out[4 * (i - 1) + k]);
      if (dot < 0.0) scale = -scale;
    }
    float f[4], norm = 0.0f;
    for (size_t k = 0; k < 4; ++k) {
      f[k] = float(q[4 * i + k] * scale);
      norm += f[k] * f[k];
    }
    norm = std::sqrt(norm);
    for (size_t k = 0; k < 4; ++k) out[4 * i + k] = f[k] / norm;
  }
  return out;
}

tinygltf::Model build_model(const intomo_gltf_scene *scene) {
  Builder b;
  tinygltf::Model &m = b.model;
  m.asset.version = "2.0";
  m.asset.generator = "intomo " + sanitize_utf8(scene->intomo_version);
  m.scenes.emplace_back();
  m.scenes[0].name = "intomo";
  m.scenes[0].extras = report_extras(scene);
  m.defaultScene = 0;

  const size_t n = scene->key_count;
  std::vector<float> times(n), positions(3 * n);
  for (size_t i = 0; i < n; ++i) times[i] = float(scene->key_time_s[i]);
  for (size_t i = 0; i < 3 * n; ++i) positions[i] = float(scene->hand_position_m[i]);

  const int skin = b.add_material("Skin", 0.80, 0.55, 0.42, 0.0, 0.6);
  const int cup = b.add_material("Cup", 0.90, 0.90, 0.88, 0.0, 0.35);
  const int path = b.add_material("Path", 1.00, 0.45, 0.05, 0.0, 1.0);
  const int start = b.add_material("Start", 0.25, 0.75, 0.30, 0.0, 0.5);
  // Only what a node uses: the validator reports unused objects.
  const int via =
      scene->via_count ? b.add_material("Via", 0.10, 0.35, 0.95, 0.0, 0.5) : -1;

  const Builder::MeshAccessors hand_geometry =
      b.add_geometry(make_sphere(kHandRadiusM, 8, 12), "Hand");
  const Builder::MeshAccessors marker_geometry =
      b.add_geometry(make_sphere(kMarkerRadiusM, 6, 10), "Marker");
  const Builder::MeshAccessors cup_geometry = b.add_geometry(make_cup(), "Cup");

  const int hand_mesh = b.add_triangle_mesh("Hand", hand_geometry, skin);
  const int cup_mesh = b.add_triangle_mesh("Cup", cup_geometry, cup);
  const int start_mesh = b.add_triangle_mesh("StartMarker", marker_geometry, start);
  const int via_mesh =
      scene->via_count ? b.add_triangle_mesh("ViaMarker", marker_geometry, via) : -1;

  tinygltf::Mesh path_mesh;
  path_mesh.name = "Path";
  {
    tinygltf::Primitive p;
    p.attributes["POSITION"] = b.add_float_accessor(
        positions, 3, TINYGLTF_TARGET_ARRAY_BUFFER, "Path positions");
    p.material = path;
    p.mode = TINYGLTF_MODE_LINE_STRIP;
    path_mesh.primitives.push_back(p);
  }
  m.meshes.push_back(path_mesh);
  const int path_mesh_index = int(m.meshes.size() - 1);

  const int hand = b.add_node(
      "Hand", hand_mesh,
      {double(positions[0]), double(positions[1]), double(positions[2])});
  // The cup stands just beyond the hand's end along the (level) direction of
  // the reach, so that the hand and palm arrive at its side and grasp it
  // there instead of entering it.
  double ahead[3] = {scene->target_m[0] - scene->start_m[0], 0.0,
                     scene->target_m[2] - scene->start_m[2]};
  const double level = std::sqrt(ahead[0] * ahead[0] + ahead[2] * ahead[2]);
  if (level > 1e-9) {
    ahead[0] /= level;
    ahead[2] /= level;
  } else {
    ahead[0] = 0.0;
    ahead[2] = 1.0;
  }
  const double cup_offset = kCupOuterRadiusM + 0.5 * kPalmLengthM + kCupClearanceM;
  b.add_node("Target", cup_mesh,
             {scene->target_m[0] + cup_offset * ahead[0], scene->target_m[1],
              scene->target_m[2] + cup_offset * ahead[2]});
  b.add_node("Start", start_mesh,
             {scene->start_m[0], scene->start_m[1], scene->start_m[2]});
  b.add_node("Path", path_mesh_index, {});
  for (size_t i = 0; i < scene->via_count; ++i) {
    const double *p = scene->via_position_m + 3 * i;
    const int node = b.add_node("Via" + std::to_string(i), via_mesh, {p[0], p[1], p[2]});
    tinygltf::Value::Object extras;
    extras["time_s"] = tinygltf::Value(scene->via_time_s[i]);
    m.nodes[size_t(node)].extras = tinygltf::Value(std::move(extras));
  }

  int shoulder = -1, elbow = -1;
  if (scene->has_arm) {
    const double l1 = scene->upper_arm_m, l2 = scene->forearm_m;
    const int body = b.add_material("Body", 0.35, 0.45, 0.60, 0.0, 0.7);
    const int torso_mesh = b.add_triangle_mesh(
        "Torso",
        b.add_geometry(make_box(kTorsoWidthM, scene->shoulder_m[1] - kSeatHeightM, kTorsoDepthM),
                       "Torso"),
        body);
    const int head_mesh =
        b.add_triangle_mesh("Head", b.add_geometry(make_sphere(kHeadRadiusM, 10, 16), "Head"), skin);
    const int upper_mesh = b.add_triangle_mesh(
        "UpperArm",
        b.add_geometry(make_limb(kUpperArmRadiusM, kUpperArmRadiusM * kLimbRadiusTaper, l1),
                       "UpperArm"),
        body);
    const int fore_mesh = b.add_triangle_mesh(
        "Forearm",
        b.add_geometry(make_limb(kForearmRadiusM, kForearmRadiusM * kLimbRadiusTaper, l2),
                       "Forearm"),
        skin);
    const double torso_z = scene->shoulder_m[2] - 0.5 * kTorsoDepthM + kUpperArmRadiusM;
    b.add_node("Torso", torso_mesh,
               {0.0, 0.5 * (scene->shoulder_m[1] + kSeatHeightM), torso_z});
    b.add_node("Head", head_mesh,
               {0.0, scene->shoulder_m[1] + 0.06 + kHeadRadiusM, torso_z});
    shoulder = b.add_node("Shoulder", -1,
                          {scene->shoulder_m[0], scene->shoulder_m[1], scene->shoulder_m[2]});
    b.add_node("UpperArm", upper_mesh, {}, shoulder);
    elbow = b.add_node("Elbow", -1, {0.0, -l1, 0.0}, shoulder);
    b.add_node("Forearm", fore_mesh, {}, elbow);
    const int palm_mesh = b.add_triangle_mesh(
        "Palm", b.add_geometry(make_box(kPalmWidthM, kPalmLengthM, kPalmThicknessM), "Palm"),
        skin);
    b.add_node("Wrist", palm_mesh, {0.0, -l2, 0.0}, elbow);
  }

  // Animation data last, in views with neither byteStride nor target.
  tinygltf::Animation animation;
  animation.name = "Reach";
  const int input = b.add_float_accessor(times, 1, 0, "Reach times");
  b.add_channel(&animation, hand, "translation", input, positions, 3, "Reach hand translation");
  if (scene->has_arm) {
    b.add_channel(&animation, shoulder, "rotation", input,
                  unit_quaternions(scene->shoulder_rotation, n), 4, "Reach shoulder rotation");
    b.add_channel(&animation, elbow, "rotation", input,
                  unit_quaternions(scene->elbow_rotation, n), 4, "Reach elbow rotation");
    // The rest pose is the first key's, so a viewer that ignores the
    // animation still shows an arm on the hand.
    m.nodes[size_t(shoulder)].rotation.assign(scene->shoulder_rotation,
                                              scene->shoulder_rotation + 4);
    m.nodes[size_t(elbow)].rotation.assign(scene->elbow_rotation, scene->elbow_rotation + 4);
  }
  animation.extras = report_extras(scene);
  m.animations.push_back(animation);

  m.buffers[0].name = "intomo";
  return std::move(b.model);
}

// Splits the GLB tinygltf wrote into its JSON text and BIN chunk.
void split_glb(const std::string &glb, std::string *json_text, std::string *bin) {
  if (glb.size() < 20 || read_u32(glb, 0) != kGlbMagic || read_u32(glb, 4) != 2 ||
      read_u32(glb, 8) != glb.size())
    throw std::runtime_error("tinygltf wrote a malformed GLB header");
  const uint32_t json_length = read_u32(glb, 12);
  if (read_u32(glb, 16) != kChunkJson || json_length > glb.size() - 20)
    throw std::runtime_error("tinygltf wrote a malformed GLB JSON chunk");
  *json_text = glb.substr(20, json_length);
  const size_t at = 20 + size_t(json_length);
  bin->clear();
  if (at == glb.size()) return;
  if (glb.size() - at < 8 || read_u32(glb, at + 4) != kChunkBin ||
      read_u32(glb, at) > glb.size() - at - 8)
    throw std::runtime_error("tinygltf wrote a malformed GLB BIN chunk");
  *bin = glb.substr(at + 8, read_u32(glb, at));
}

void append_u32(std::string *out, size_t value) {
  for (int k = 0; k < 4; ++k) out->push_back(char((value >> (8 * k)) & 0xFFu));
}

// A GLB of the JSON text (padded with spaces) and the buffer's bytes (padded
// with zeros), each chunk a multiple of 4 bytes.
std::string make_glb(std::string json_text, const char *bin, size_t bin_length) {
  while (json_text.size() % 4 != 0) json_text.push_back(' ');
  const size_t bin_padded = (bin_length + 3) & ~size_t(3);
  const size_t total = 12 + 8 + json_text.size() + (bin_length ? 8 + bin_padded : 0);
  if (total > 0xFFFFFFFFu) throw std::length_error("GLB larger than 4 GiB");
  std::string glb;
  glb.reserve(total);
  append_u32(&glb, kGlbMagic);
  append_u32(&glb, 2);
  append_u32(&glb, total);
  append_u32(&glb, json_text.size());
  append_u32(&glb, kChunkJson);
  glb += json_text;
  if (bin_length) {
    append_u32(&glb, bin_padded);
    append_u32(&glb, kChunkBin);
    glb.append(bin, bin_length);
    glb.append(bin_padded - bin_length, '\0');
  }
  return glb;
}

// tinygltf serialises the model as a GLB; its JSON chunk is then patched
// (tinygltf 2.7 writes an empty array Value as null) and written out as a GLB
// again or as a .gltf text naming the .bin.
intomo_status write_memory(const intomo_gltf_scene *scene, intomo_gltf_format format,
                           const char *bin_uri, intomo_bytes *gltf, intomo_bytes *bin,
                           intomo_error *err) {
  const tinygltf::Model model = build_model(scene);
  std::ostringstream stream(std::ios::out | std::ios::binary);
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, stream, false, true) || !stream)
    return intomo_error_set(err, INTOMO_ERR_INTERNAL,
                            "glTF export: tinygltf could not serialise the clip");

  std::string json_text, bin_chunk;
  split_glb(stream.str(), &json_text, &bin_chunk);
  nlohmann::json doc = nlohmann::json::parse(json_text);
  if (scene->via_count == 0) {
    doc.at("scenes").at(0).at("extras")["via_time_s"] = nlohmann::json::array();
    doc.at("animations").at(0).at("extras")["via_time_s"] = nlohmann::json::array();
  }
  nlohmann::json &buffer = doc.at("buffers").at(0);
  const size_t byte_length = buffer.at("byteLength").get<size_t>();
  if (byte_length != model.buffers[0].data.size() || byte_length > bin_chunk.size())
    throw std::runtime_error("GLB BIN chunk and buffer byteLength disagree");

  if (format == INTOMO_GLTF_BINARY) {
    const std::string glb = make_glb(doc.dump(), bin_chunk.data(), byte_length);
    copy_out(glb.data(), glb.size(), gltf);
    return INTOMO_OK;
  }

  buffer["uri"] = uri_encode(bin_uri);
  const std::string text = doc.dump(2) + "\n";
  intomo_bytes json_out = {nullptr, 0};
  copy_out(text.data(), text.size(), &json_out);
  try {
    copy_out(bin_chunk.data(), byte_length, bin);
  } catch (...) {
    std::free(json_out.data);
    throw;
  }
  *gltf = json_out;
  return INTOMO_OK;
}

}  // namespace

extern "C" intomo_status intomo_gltf_write_memory(const intomo_gltf_scene *scene,
                                                  intomo_gltf_format format,
                                                  const char *bin_uri,
                                                  intomo_bytes *gltf,
                                                  intomo_bytes *bin,
                                                  intomo_error *err) {
  if (gltf) *gltf = intomo_bytes{nullptr, 0};
  if (bin) *bin = intomo_bytes{nullptr, 0};
  if (!gltf)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: no output buffer");
  if (format != INTOMO_GLTF_BINARY && format != INTOMO_GLTF_TEXT)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: unknown format %d", int(format));
  if (format == INTOMO_GLTF_TEXT && (!bin || !bin_uri || !bin_uri[0]))
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                            "glTF export: a .gltf needs a .bin buffer and its uri");
  const intomo_status status = check_scene(scene, err);
  if (status != INTOMO_OK) return status;
  try {
    return write_memory(scene, format, bin_uri, gltf, bin, err);
  } catch (const std::bad_alloc &) {
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF export: out of memory");
  } catch (const std::length_error &e) {
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "glTF export: %s", e.what());
  } catch (const std::exception &e) {
    return intomo_error_set(err, INTOMO_ERR_INTERNAL, "glTF export: %s", e.what());
  } catch (...) {
    return intomo_error_set(err, INTOMO_ERR_INTERNAL,
                            "glTF export: unexpected exception");
  }
}
