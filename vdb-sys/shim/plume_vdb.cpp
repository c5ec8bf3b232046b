// plume_vdb.cpp: plume's C++17 shim over OpenVDB 10. See plume_vdb.h for the contract.
//
// Every exported function runs its body inside `guarded`, which turns any C++ exception
// into a status and a thread-local message, so nothing ever unwinds into Rust.

#include "plume_vdb.h"

#include <openvdb/openvdb.h>
#include <openvdb/io/File.h>
#include <openvdb/io/Stream.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <new>
#include <string>
#include <type_traits>
#include <vector>

namespace {

thread_local std::string t_error;
std::once_flag g_init_once;

// Records `message` for this thread. Never throws: it runs outside `guarded` too.
PvStatus fail(PvStatus status, const std::string &message) noexcept {
    try {
        t_error = message;
    } catch (...) {
        t_error.clear();
    }
    return status;
}

PvStatus fail(PvStatus status, const char *message) noexcept {
    try {
        t_error = message;
    } catch (...) {
        t_error.clear();
    }
    return status;
}

// Runs `body`, mapping every exception to `on_throw` (or PV_ERR_INTERNAL for allocation
// failures and non-standard exceptions).
template <class Body> PvStatus guarded(PvStatus on_throw, Body &&body) noexcept {
    try {
        std::call_once(g_init_once, [] { openvdb::initialize(); });
        return body();
    } catch (const std::bad_alloc &) {
        // While reading a file this is almost always a damaged size field, not a real
        // shortage: report it as the file's fault.
        if (on_throw == PV_ERR_CORRUPT)
            return fail(PV_ERR_CORRUPT, "file is damaged or truncated: reading it asked for more "
                                        "memory than there is (a size field is garbage)");
        return fail(PV_ERR_INTERNAL, "out of memory");
    } catch (const openvdb::Exception &e) {
        return fail(on_throw, e.what());
    } catch (const std::exception &e) {
        return fail(on_throw, e.what());
    } catch (...) {
        return fail(PV_ERR_INTERNAL, "unknown C++ exception");
    }
}

#define PV_REQUIRE(cond, what)                                                               \
    do {                                                                                     \
        if (!(cond)) return fail(PV_ERR_INVALID_ARGUMENT, what);                            \
    } while (0)

// ---- metadata ------------------------------------------------------------------------

struct MetaItem {
    std::string key, type_name, text;
    PvMetaKind kind = PV_META_OTHER;
    int64_t ints[3] = {0, 0, 0};
    double reals[3] = {0, 0, 0};
};

template <class T> const openvdb::TypedMetadata<T> *as(const openvdb::Metadata &m) {
    return dynamic_cast<const openvdb::TypedMetadata<T> *>(&m);
}

MetaItem describe_meta(const std::string &key, const openvdb::Metadata &m) {
    MetaItem item;
    item.key = key;
    item.type_name = m.typeName();
    item.text = m.str();
    if (auto s = as<std::string>(m)) {
        item.kind = PV_META_STRING;
        item.text = s->value();
    } else if (auto b = as<bool>(m)) {
        item.kind = PV_META_BOOL;
        item.ints[0] = b->value() ? 1 : 0;
    } else if (auto i = as<int32_t>(m)) {
        item.kind = PV_META_INT32;
        item.ints[0] = i->value();
    } else if (auto l = as<int64_t>(m)) {
        item.kind = PV_META_INT64;
        item.ints[0] = l->value();
    } else if (auto f = as<float>(m)) {
        item.kind = PV_META_FLOAT;
        item.reals[0] = f->value();
    } else if (auto d = as<double>(m)) {
        item.kind = PV_META_DOUBLE;
        item.reals[0] = d->value();
    } else if (auto vi = as<openvdb::Vec3i>(m)) {
        item.kind = PV_META_VEC3I;
        for (int c = 0; c < 3; ++c) item.ints[c] = vi->value()[c];
    } else if (auto vs = as<openvdb::Vec3s>(m)) {
        item.kind = PV_META_VEC3S;
        for (int c = 0; c < 3; ++c) item.reals[c] = vs->value()[c];
    } else if (auto vd = as<openvdb::Vec3d>(m)) {
        item.kind = PV_META_VEC3D;
        for (int c = 0; c < 3; ++c) item.reals[c] = vd->value()[c];
    }
    return item;
}

std::vector<MetaItem> describe_map(const openvdb::MetaMap &map) {
    std::vector<MetaItem> items;
    for (auto it = map.beginMeta(); it != map.endMeta(); ++it) {
        if (it->second) items.push_back(describe_meta(it->first, *it->second));
    }
    return items;
}

void export_meta(const MetaItem &item, PvMetaEntry *out) {
    out->key = item.key.c_str();
    out->kind = item.kind;
    out->type_name = item.type_name.c_str();
    out->text = item.text.c_str();
    for (int c = 0; c < 3; ++c) {
        out->ints[c] = item.ints[c];
        out->reals[c] = item.reals[c];
    }
}

// ---- file checks -----------------------------------------------------------------------

// Classifies a path before OpenVDB sees it: missing, empty, or foreign.
PvStatus check_file(const std::string &path) {
    // An ifstream opens a directory and reads nothing from it: name it for what it is.
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        return fail(PV_ERR_NOT_FOUND, "it is a directory");
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        return fail(PV_ERR_NOT_FOUND, std::filesystem::exists(path, ec)
                                          ? "no permission to read it"
                                          : "no such file");
    }
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    if (size == 0) return fail(PV_ERR_EMPTY, "0 bytes");
    in.seekg(0, std::ios::beg);
    int64_t magic = 0;
    in.read(reinterpret_cast<char *>(&magic), sizeof(magic));
    if (!in || magic != openvdb::OPENVDB_MAGIC) {
        return fail(PV_ERR_NOT_VDB, "no VDB magic number at the start (" + std::to_string(size) +
                                        " bytes)");
    }
    return PV_OK;
}

// ---- grid description ----------------------------------------------------------------

using ReadableGridTypes =
    openvdb::TypeList<openvdb::FloatGrid, openvdb::DoubleGrid, openvdb::Int32Grid,
                      openvdb::Int64Grid, openvdb::Vec3IGrid, openvdb::Vec3SGrid,
                      openvdb::Vec3DGrid, openvdb::BoolGrid, openvdb::MaskGrid>;

template <class V> double scalar_of(const V &v) {
    if constexpr (openvdb::VecTraits<V>::IsVec) {
        double sq = 0;
        for (int c = 0; c < openvdb::VecTraits<V>::Size; ++c) sq += double(v[c]) * double(v[c]);
        return std::sqrt(sq);
    } else {
        return double(v);
    }
}

template <class V> void background_of(const V &v, double out[3]) {
    if constexpr (openvdb::VecTraits<V>::IsVec) {
        for (int c = 0; c < 3; ++c) out[c] = double(v[c]);
    } else {
        out[0] = double(v);
    }
}

// Fills the typed parts of PvGridInfo: background and value range over active values.
// Leaves are scanned through their value masks and tiles through an iterator that stops
// above the leaf level: a plain ValueOnCIter over a 2-M-voxel grid took 4x longer.
struct TypedInfo {
    PvGridInfo *info;
    template <class GridT> void operator()(const GridT &grid) const {
        using V = typename GridT::ValueType;
        using TreeT = typename GridT::TreeType;
        background_of(grid.background(), info->background);
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        bool any = false;
        auto see = [&](const V &v) {
            const double s = scalar_of<V>(v);
            lo = std::min(lo, s);
            hi = std::max(hi, s);
            any = true;
        };
        for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf)
            for (auto it = leaf->cbeginValueOn(); it; ++it) see(*it);
        auto tiles = grid.tree().cbeginValueOn();
        tiles.setMaxDepth(TreeT::ValueOnCIter::LEAF_DEPTH - 1);
        for (; tiles; ++tiles) see(*tiles);
        info->has_range = any ? 1 : 0;
        info->range_min = any ? lo : 0.0;
        info->range_max = any ? hi : 0.0;
    }
};

}  // namespace

// ---- handles -----------------------------------------------------------------------------

struct PvFile {
    std::string path;
    openvdb::GridPtrVec grids;  // read whole at open; shared read-only by grid handles
    std::vector<std::string> grid_names;
    std::vector<MetaItem> meta;
};

struct PvGrid {
    openvdb::GridBase::Ptr grid;
    std::string value_type, grid_class;
    PvGridInfo info{};
    std::vector<MetaItem> meta;
    std::vector<const void *> leaves;  // const LeafNode* of the grid's tree type
    std::vector<PvTile> tiles;
};

struct PvWriter {
    openvdb::GridPtrVec grids;
    openvdb::MetaMap file_meta;
    openvdb::GridBase::Ptr current;
    PvValueKind kind = PV_VALUE_FLOAT;
};

namespace {

template <class GridT> void index_leaves_and_tiles(const GridT &grid, PvGrid &g) {
    for (auto it = grid.tree().cbeginLeaf(); it; ++it) g.leaves.push_back(it.getLeaf());
    auto it = grid.tree().cbeginValueOn();
    it.setMaxDepth(GridT::TreeType::ValueOnCIter::LEAF_DEPTH - 1);  // tiles only
    for (; it; ++it) {
        if (it.isVoxelValue()) continue;
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        PvTile tile{};
        for (int c = 0; c < 3; ++c) tile.origin[c] = box.min()[c];
        tile.dim = box.dim().x();
        const auto v = *it;
        if constexpr (openvdb::VecTraits<typename GridT::ValueType>::IsVec) {
            for (int c = 0; c < 3; ++c) tile.value[c] = float(v[c]);
        } else {
            tile.value[0] = float(v);
        }
        g.tiles.push_back(tile);
    }
}

PvStatus wrong_type(const PvGrid *grid, const char *wanted) {
    return fail(PV_ERR_WRONG_TYPE, "grid has value type " + grid->value_type + ", expected " + wanted);
}

template <class GridT, size_t N>
PvStatus read_leaf(const PvGrid *grid, size_t index, int32_t origin[3], float *values,
                   uint64_t mask[8]) {
    using Leaf = typename GridT::TreeType::LeafNodeType;
    PV_REQUIRE(index < grid->leaves.size(), "leaf index out of range");
    PV_REQUIRE(origin && values && mask, "NULL output pointer");
    const Leaf *leaf = static_cast<const Leaf *>(grid->leaves[index]);
    const openvdb::Coord o = leaf->origin();
    for (int c = 0; c < 3; ++c) origin[c] = o[c];
    for (openvdb::Index i = 0; i < Leaf::SIZE; ++i) {
        const auto v = leaf->getValue(i);
        if constexpr (N == 1) {
            values[i] = v;
        } else {
            for (size_t c = 0; c < N; ++c) values[N * i + c] = v[c];
        }
    }
    std::memset(mask, 0, 8 * sizeof(uint64_t));
    for (auto it = leaf->getValueMask().beginOn(); it; ++it) {
        const openvdb::Index n = it.pos();
        mask[n >> 6] |= uint64_t(1) << (n & 63);
    }
    return PV_OK;
}

bool is_affine(const double m[16]) {
    return m[3] == 0.0 && m[7] == 0.0 && m[11] == 0.0 && m[15] == 1.0;
}

openvdb::math::Mat4d to_mat(const double m[16]) {
    openvdb::math::Mat4d mat;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) mat(r, c) = m[4 * r + c];
    return mat;
}

}  // namespace

// ---- exported functions --------------------------------------------------------------------

extern "C" {

const char *pv_last_error(void) { return t_error.c_str(); }

const char *pv_openvdb_version(void) { return openvdb::getLibraryVersionString(); }

PvStatus pv_file_open(const char *path, PvFile **out) {
    return guarded(PV_ERR_CORRUPT, [&]() -> PvStatus {
        PV_REQUIRE(path && out, "NULL path or output pointer");
        *out = nullptr;
        if (PvStatus s = check_file(path); s != PV_OK) return s;
        // The whole file is read now, through a stream whose state we can check: OpenVDB's
        // io::File does not report a read past the end of a truncated header, and with
        // delayed loading a file truncated late made it allocate ~10 GB before failing.
        std::ifstream in(path, std::ios::binary);
        if (!in) return fail(PV_ERR_NOT_FOUND, "cannot open file for reading");
        // A read past the end throws at once, before OpenVDB can act on a size field that
        // the failed read left unset (which made it allocate gigabytes).
        in.exceptions(std::ios::failbit | std::ios::badbit);
        std::unique_ptr<openvdb::io::Stream> stream;
        try {
            stream = std::make_unique<openvdb::io::Stream>(in, /*delayLoad=*/false);
        } catch (const std::ios_base::failure &) {
            return fail(PV_ERR_CORRUPT,
                        "OpenVDB's read ran past the end of the data");
        }
        auto handle = std::make_unique<PvFile>();
        handle->path = path;
        if (auto grids = stream->getGrids()) handle->grids = *grids;
        for (const auto &grid : handle->grids) {
            if (!grid) return fail(PV_ERR_CORRUPT, "OpenVDB returned a NULL grid");
            // OpenVDB's unique names: a repeated name gets a [n] suffix, as io::File does.
            std::string name = grid->getName();
            size_t seen = 0;
            for (const auto &n : handle->grid_names) seen += (n == name || n.rfind(name + "[", 0) == 0);
            if (seen) name += "[" + std::to_string(seen) + "]";
            handle->grid_names.push_back(name);
        }
        if (auto meta = stream->getMetadata()) handle->meta = describe_map(*meta);
        *out = handle.release();
        return PV_OK;
    });
}

void pv_file_free(PvFile *file) { delete file; }

PvStatus pv_file_grid_count(const PvFile *file, size_t *out) {
    PV_REQUIRE(file && out, "NULL file or output pointer");
    *out = file->grid_names.size();
    return PV_OK;
}

PvStatus pv_file_grid_name(const PvFile *file, size_t index, const char **out) {
    PV_REQUIRE(file && out, "NULL file or output pointer");
    PV_REQUIRE(index < file->grid_names.size(), "grid index out of range");
    *out = file->grid_names[index].c_str();
    return PV_OK;
}

PvStatus pv_file_meta_count(const PvFile *file, size_t *out) {
    PV_REQUIRE(file && out, "NULL file or output pointer");
    *out = file->meta.size();
    return PV_OK;
}

PvStatus pv_file_meta_entry(const PvFile *file, size_t index, PvMetaEntry *out) {
    PV_REQUIRE(file && out, "NULL file or output pointer");
    PV_REQUIRE(index < file->meta.size(), "metadata index out of range");
    export_meta(file->meta[index], out);
    return PV_OK;
}

PvStatus pv_file_read_grid(const PvFile *file, const char *name, PvGrid **out) {
    return guarded(PV_ERR_CORRUPT, [&]() -> PvStatus {
        PV_REQUIRE(file && name && out, "NULL file, name or output pointer");
        *out = nullptr;
        openvdb::GridBase::Ptr base;
        for (size_t i = 0; i < file->grid_names.size(); ++i)
            if (file->grid_names[i] == name) base = file->grids[i];
        if (!base) return fail(PV_ERR_NO_SUCH_GRID, "no grid of that name");

        const openvdb::math::Transform &xf = base->transform();
        if (!xf.isLinear()) {
            return fail(PV_ERR_NON_AFFINE,
                        "index-to-world transform is " + xf.mapType() +
                            ", not affine (frustum and other non-linear maps are not supported)");
        }

        auto g = std::make_unique<PvGrid>();
        g->grid = base;
        g->value_type = base->valueType();
        g->grid_class = openvdb::GridBase::gridClassToString(base->getGridClass());
        g->meta = describe_map(*base);

        PvGridInfo &info = g->info;
        info.value_type = g->value_type.c_str();
        info.grid_class = g->grid_class.c_str();
        info.saved_as_half = base->saveFloatAsHalf() ? 1 : 0;
        info.active_voxels = base->activeVoxelCount();
        info.leaf_count = base->baseTree().leafCount();
        info.active_tile_count = base->baseTree().activeTileCount();
        const openvdb::CoordBBox box = base->evalActiveVoxelBoundingBox();
        for (int c = 0; c < 3; ++c) {
            info.bbox_min[c] = info.active_voxels ? box.min()[c] : 0;
            info.bbox_max[c] = info.active_voxels ? box.max()[c] : 0;
        }
        const openvdb::Vec3d vs = base->voxelSize();
        for (int c = 0; c < 3; ++c) info.voxel_size[c] = vs[c];
        const openvdb::math::Mat4d m = xf.baseMap()->getAffineMap()->getMat4();
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) info.index_to_world[4 * r + c] = m(r, c);
        base->apply<ReadableGridTypes>(TypedInfo{&info});

        if (auto fg = openvdb::GridBase::grid<openvdb::FloatGrid>(base)) {
            index_leaves_and_tiles(*fg, *g);
        } else if (auto vg = openvdb::GridBase::grid<openvdb::Vec3SGrid>(base)) {
            index_leaves_and_tiles(*vg, *g);
        }
        *out = g.release();
        return PV_OK;
    });
}

void pv_grid_free(PvGrid *grid) { delete grid; }

PvStatus pv_grid_info(const PvGrid *grid, PvGridInfo *out) {
    PV_REQUIRE(grid && out, "NULL grid or output pointer");
    *out = grid->info;
    return PV_OK;
}

PvStatus pv_grid_meta_count(const PvGrid *grid, size_t *out) {
    PV_REQUIRE(grid && out, "NULL grid or output pointer");
    *out = grid->meta.size();
    return PV_OK;
}

PvStatus pv_grid_meta_entry(const PvGrid *grid, size_t index, PvMetaEntry *out) {
    PV_REQUIRE(grid && out, "NULL grid or output pointer");
    PV_REQUIRE(index < grid->meta.size(), "metadata index out of range");
    export_meta(grid->meta[index], out);
    return PV_OK;
}

PvStatus pv_grid_leaf_f32(const PvGrid *grid, size_t index, int32_t origin[3], float values[512],
                          uint64_t mask[8]) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(grid, "NULL grid");
        if (grid->value_type != "float") return wrong_type(grid, "float");
        return read_leaf<openvdb::FloatGrid, 1>(grid, index, origin, values, mask);
    });
}

PvStatus pv_grid_leaf_vec3(const PvGrid *grid, size_t index, int32_t origin[3],
                           float values[1536], uint64_t mask[8]) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(grid, "NULL grid");
        if (grid->value_type != "vec3s") return wrong_type(grid, "vec3s");
        return read_leaf<openvdb::Vec3SGrid, 3>(grid, index, origin, values, mask);
    });
}

PvStatus pv_grid_tile(const PvGrid *grid, size_t index, PvTile *out) {
    PV_REQUIRE(grid && out, "NULL grid or output pointer");
    PV_REQUIRE(index < grid->tiles.size(), "tile index out of range");
    *out = grid->tiles[index];
    return PV_OK;
}

PvStatus pv_grid_probe(const PvGrid *grid, const int32_t ijk[3], float value[3], int *active) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(grid && ijk && value && active, "NULL argument");
        const openvdb::Coord c(ijk[0], ijk[1], ijk[2]);
        if (auto fg = openvdb::GridBase::constGrid<openvdb::FloatGrid>(grid->grid)) {
            auto acc = fg->getConstAccessor();
            value[0] = acc.getValue(c);
            value[1] = value[2] = 0.0f;
            *active = acc.isValueOn(c) ? 1 : 0;
            return PV_OK;
        }
        if (auto vg = openvdb::GridBase::constGrid<openvdb::Vec3SGrid>(grid->grid)) {
            auto acc = vg->getConstAccessor();
            const openvdb::Vec3s v = acc.getValue(c);
            for (int k = 0; k < 3; ++k) value[k] = v[k];
            *active = acc.isValueOn(c) ? 1 : 0;
            return PV_OK;
        }
        return wrong_type(grid, "float or vec3s");
    });
}

PvStatus pv_writer_new(PvWriter **out) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(out, "NULL output pointer");
        *out = new PvWriter();
        return PV_OK;
    });
}

void pv_writer_free(PvWriter *writer) { delete writer; }

PvStatus pv_writer_begin_grid(PvWriter *writer, const char *name, PvValueKind kind,
                              const char *grid_class, const double index_to_world[16],
                              const float background[3], int save_as_half) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(writer && name && grid_class && index_to_world && background, "NULL argument");
        PV_REQUIRE(kind == PV_VALUE_FLOAT || kind == PV_VALUE_VEC3S, "unknown value kind");
        for (int i = 0; i < 16; ++i) PV_REQUIRE(std::isfinite(index_to_world[i]), "transform has NaN/Inf");
        if (!is_affine(index_to_world))
            return fail(PV_ERR_NON_AFFINE, "index_to_world last column must be (0, 0, 0, 1)");
        const openvdb::math::Mat4d mat = to_mat(index_to_world);
        PV_REQUIRE(std::abs(mat.getMat3().det()) > 0.0, "transform is singular");
        openvdb::GridBase::Ptr grid;
        if (kind == PV_VALUE_FLOAT) {
            grid = openvdb::FloatGrid::create(background[0]);
        } else {
            grid = openvdb::Vec3SGrid::create(openvdb::Vec3s(background[0], background[1], background[2]));
        }
        grid->setName(name);
        grid->setGridClass(openvdb::GridBase::stringToGridClass(grid_class));
        grid->setTransform(openvdb::math::Transform::createLinearTransform(mat));
        grid->setSaveFloatAsHalf(save_as_half != 0);
        writer->grids.push_back(grid);
        writer->current = grid;
        writer->kind = kind;
        return PV_OK;
    });
}

PvStatus pv_writer_leaf(PvWriter *writer, const int32_t origin[3], const float *values,
                        const uint64_t mask[8]) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(writer && origin && values && mask, "NULL argument");
        PV_REQUIRE(writer->current, "no grid begun");
        PV_REQUIRE((origin[0] & 7) == 0 && (origin[1] & 7) == 0 && (origin[2] & 7) == 0,
                   "leaf origin not a multiple of 8");
        const openvdb::Coord o(origin[0], origin[1], origin[2]);
        auto active = [&](openvdb::Index n) { return (mask[n >> 6] >> (n & 63)) & 1; };
        if (writer->kind == PV_VALUE_FLOAT) {
            auto grid = openvdb::GridBase::grid<openvdb::FloatGrid>(writer->current);
            auto *leaf = grid->tree().touchLeaf(o);
            for (openvdb::Index n = 0; n < 512; ++n) {
                leaf->setValueOnly(n, values[n]);
                leaf->setActiveState(n, active(n));
            }
        } else {
            auto grid = openvdb::GridBase::grid<openvdb::Vec3SGrid>(writer->current);
            auto *leaf = grid->tree().touchLeaf(o);
            for (openvdb::Index n = 0; n < 512; ++n) {
                leaf->setValueOnly(n, openvdb::Vec3s(values[3 * n], values[3 * n + 1], values[3 * n + 2]));
                leaf->setActiveState(n, active(n));
            }
        }
        return PV_OK;
    });
}

PvStatus pv_writer_tile(PvWriter *writer, const PvTile *tile) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(writer && tile, "NULL argument");
        PV_REQUIRE(writer->current, "no grid begun");
        openvdb::Index level = 0;
        if (tile->dim == 8) level = 1;
        else if (tile->dim == 128) level = 2;
        else if (tile->dim == 4096) level = 3;
        PV_REQUIRE(level != 0, "tile dim must be 8, 128 or 4096");
        for (int c = 0; c < 3; ++c)
            PV_REQUIRE(tile->origin[c] % tile->dim == 0, "tile origin not aligned to its dim");
        const openvdb::Coord o(tile->origin[0], tile->origin[1], tile->origin[2]);
        if (writer->kind == PV_VALUE_FLOAT) {
            openvdb::GridBase::grid<openvdb::FloatGrid>(writer->current)->tree().addTile(level, o, tile->value[0], true);
        } else {
            const openvdb::Vec3s v(tile->value[0], tile->value[1], tile->value[2]);
            openvdb::GridBase::grid<openvdb::Vec3SGrid>(writer->current)->tree().addTile(level, o, v, true);
        }
        return PV_OK;
    });
}

PvStatus pv_writer_meta(PvWriter *writer, int on_file, const PvMetaEntry *e) {
    return guarded(PV_ERR_INTERNAL, [&]() -> PvStatus {
        PV_REQUIRE(writer && e && e->key, "NULL argument");
        PV_REQUIRE(on_file || writer->current, "no grid begun");
        openvdb::MetaMap &map = on_file ? writer->file_meta : *writer->current;
        const std::string key = e->key;
        switch (e->kind) {
        case PV_META_STRING:
            PV_REQUIRE(e->text, "NULL string value");
            map.insertMeta(key, openvdb::StringMetadata(e->text));
            break;
        case PV_META_BOOL: map.insertMeta(key, openvdb::BoolMetadata(e->ints[0] != 0)); break;
        case PV_META_INT32: map.insertMeta(key, openvdb::Int32Metadata(int32_t(e->ints[0]))); break;
        case PV_META_INT64: map.insertMeta(key, openvdb::Int64Metadata(e->ints[0])); break;
        case PV_META_FLOAT: map.insertMeta(key, openvdb::FloatMetadata(float(e->reals[0]))); break;
        case PV_META_DOUBLE: map.insertMeta(key, openvdb::DoubleMetadata(e->reals[0])); break;
        case PV_META_VEC3I:
            map.insertMeta(key, openvdb::Vec3IMetadata(openvdb::Vec3i(int(e->ints[0]), int(e->ints[1]), int(e->ints[2]))));
            break;
        case PV_META_VEC3S:
            map.insertMeta(key, openvdb::Vec3SMetadata(openvdb::Vec3s(float(e->reals[0]), float(e->reals[1]), float(e->reals[2]))));
            break;
        case PV_META_VEC3D:
            map.insertMeta(key, openvdb::Vec3DMetadata(openvdb::Vec3d(e->reals[0], e->reals[1], e->reals[2])));
            break;
        default: return fail(PV_ERR_INVALID_ARGUMENT, "metadata kind cannot be written");
        }
        return PV_OK;
    });
}

PvStatus pv_writer_write(PvWriter *writer, const char *path) {
    return guarded(PV_ERR_WRITE, [&]() -> PvStatus {
        PV_REQUIRE(writer && path, "NULL argument");
        openvdb::io::File file(path);
        file.write(writer->grids, writer->file_meta);
        file.close();
        return PV_OK;
    });
}

PvStatus pv_fixture_write_frustum(const char *path) {
    return guarded(PV_ERR_WRITE, [&]() -> PvStatus {
        PV_REQUIRE(path, "NULL path");
        const openvdb::BBoxd box(openvdb::Vec3d(0.0), openvdb::Vec3d(15.0));
        auto grid = openvdb::FloatGrid::create(0.0f);
        grid->setName("density");
        grid->setTransform(openvdb::math::Transform::createFrustumTransform(box, 0.5, 2.0, 0.1));
        grid->tree().setValue(openvdb::Coord(1, 2, 3), 1.0f);
        openvdb::io::File file(path);
        file.write({grid});
        file.close();
        return PV_OK;
    });
}

}  // extern "C"
