// plume_oiio.cpp: plume's C++17 shim over OpenImageIO 2.4. See plume_oiio.h for the
// contract: every entry point catches every exception and reports through PoStatus and a
// per-thread message.

#include "plume_oiio.h"

#include <OpenImageIO/deepdata.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <memory>
#include <new>
#include <string>
#include <system_error>
#include <vector>

struct PoImage {
    std::unique_ptr<OIIO::ImageInput> input;
    std::string format;
    std::string colorspace;
    std::vector<std::string> channels;
    size_t values = 0;
};

struct PoDeep {
    OIIO::ImageBuf buf;
};

namespace {

thread_local std::string last_error;

PoStatus fail(PoStatus status, std::string message) {
    last_error = std::move(message);
    return status;
}

// An OpenImageIO message on one line, without a trailing newline.
std::string one_line(std::string message) {
    for (char &c : message) {
        if (c == '\n') c = ' ';
    }
    while (!message.empty() && message.back() == ' ') message.pop_back();
    return message.empty() ? std::string("OpenImageIO gave no reason") : message;
}

template <typename F> PoStatus guarded(F &&body) {
    try {
        last_error.clear();
        return body();
    } catch (const std::bad_alloc &) {
        return fail(PO_ERR_INTERNAL, "out of memory");
    } catch (const std::exception &e) {
        return fail(PO_ERR_INTERNAL, std::string("OpenImageIO threw: ") + e.what());
    } catch (...) {
        return fail(PO_ERR_INTERNAL, "OpenImageIO threw an unknown exception");
    }
}

} // namespace

extern "C" {

const char *po_last_error(void) { return last_error.c_str(); }

PoStatus po_image_open(const char *path, PoImage **out, PoImageInfo *info) {
    return guarded([&]() -> PoStatus {
        if (path == nullptr || out == nullptr || info == nullptr) {
            return fail(PO_ERR_INVALID_ARGUMENT, "NULL argument to po_image_open");
        }
        *out = nullptr;
        std::error_code ec;
        const auto status = std::filesystem::status(path, ec);
        if (ec || !std::filesystem::exists(status)) {
            return fail(PO_ERR_NOT_FOUND, "no such file");
        }
        if (!std::filesystem::is_regular_file(status)) {
            return fail(PO_ERR_NOT_FOUND, "not a regular file");
        }
        if (std::filesystem::file_size(path, ec) == 0 && !ec) {
            return fail(PO_ERR_EMPTY, "0 bytes");
        }
        auto input = OIIO::ImageInput::open(path);
        if (!input) {
            const std::string why = one_line(OIIO::geterror());
            // A reader that accepts the file's signature but cannot open it means a
            // damaged file; no reader accepting it means a foreign one.
            auto probe = OIIO::ImageInput::create(path);
            OIIO::geterror();
            if (probe && probe->valid_file(path)) {
                return fail(PO_ERR_CORRUPT, why);
            }
            return fail(PO_ERR_NOT_IMAGE, "no OpenImageIO reader recognises it (" + why + ")");
        }
        const OIIO::ImageSpec &spec = input->spec();
        if (spec.deep) {
            return fail(PO_ERR_UNSUPPORTED, "a deep image");
        }
        if (spec.depth > 1) {
            return fail(PO_ERR_UNSUPPORTED, "a volume image (depth " + std::to_string(spec.depth) + ")");
        }
        if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
            return fail(PO_ERR_UNSUPPORTED, "an image without pixels");
        }
        auto image = std::make_unique<PoImage>();
        image->format = input->format_name();
        image->colorspace = spec.get_string_attribute("oiio:ColorSpace");
        for (int c = 0; c < spec.nchannels; ++c) {
            image->channels.push_back(c < int(spec.channelnames.size()) ? spec.channelnames[c]
                                                                         : std::string());
        }
        image->values = size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels);
        info->width = spec.width;
        info->height = spec.height;
        info->channels = spec.nchannels;
        info->is_float = spec.format.is_floating_point() ? 1 : 0;
        info->bits = int32_t(spec.format.size() * 8);
        if (spec.get_int_attribute("oiio:BitsPerSample") > 0) {
            info->bits = spec.get_int_attribute("oiio:BitsPerSample");
        }
        image->input = std::move(input);
        *out = image.release();
        return PO_OK;
    });
}

const char *po_image_format(const PoImage *image) {
    return image == nullptr ? "" : image->format.c_str();
}

const char *po_image_colorspace(const PoImage *image) {
    return image == nullptr ? "" : image->colorspace.c_str();
}

const char *po_image_channel_name(const PoImage *image, int32_t index) {
    if (image == nullptr || index < 0 || size_t(index) >= image->channels.size()) return nullptr;
    return image->channels[size_t(index)].c_str();
}

PoStatus po_image_read(PoImage *image, float *pixels, size_t count) {
    return guarded([&]() -> PoStatus {
        if (image == nullptr || pixels == nullptr) {
            return fail(PO_ERR_INVALID_ARGUMENT, "NULL argument to po_image_read");
        }
        if (count != image->values) {
            return fail(PO_ERR_INVALID_ARGUMENT,
                        "buffer of " + std::to_string(count) + " floats for an image of " +
                            std::to_string(image->values));
        }
        const int channels = int(image->channels.size());
        if (!image->input->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, pixels)) {
            return fail(PO_ERR_CORRUPT, one_line(image->input->geterror()));
        }
        return PO_OK;
    });
}

void po_image_close(PoImage *image) {
    try {
        if (image != nullptr && image->input) image->input->close();
    } catch (...) {
    }
    delete image;
}

PoStatus po_deep_write(const char *path, const PoDeepImage *image, const char *const *string_names,
                       const char *const *string_values, int32_t string_count,
                       const char *const *matrix_names, const float *matrices,
                       int32_t matrix_count) {
    return guarded([&]() -> PoStatus {
        if (path == nullptr || image == nullptr || image->names == nullptr ||
            image->counts == nullptr || (image->values == nullptr && image->value_count > 0) ||
            (string_count > 0 && (string_names == nullptr || string_values == nullptr)) ||
            (matrix_count > 0 && (matrix_names == nullptr || matrices == nullptr))) {
            return fail(PO_ERR_INVALID_ARGUMENT, "NULL argument to po_deep_write");
        }
        const int channels = image->channels;
        const PoDeepWindow &w = image->window;
        if (w.width <= 0 || w.height <= 0 || channels <= 0 || w.x < 0 || w.y < 0 ||
            int64_t(w.x) + w.width > w.full_width || int64_t(w.y) + w.height > w.full_height) {
            return fail(PO_ERR_INVALID_ARGUMENT, "a deep image's window outside its frame");
        }
        const int64_t pixels = int64_t(w.width) * int64_t(w.height);
        uint64_t samples = 0;
        for (int64_t p = 0; p < pixels; ++p) samples += image->counts[p];
        if (samples * uint64_t(channels) != image->value_count) {
            return fail(PO_ERR_INVALID_ARGUMENT,
                        std::to_string(image->value_count) + " values for " +
                            std::to_string(samples) + " samples of " + std::to_string(channels) +
                            " channels");
        }
        OIIO::ImageSpec spec(w.width, w.height, channels, OIIO::TypeDesc::FLOAT);
        spec.x = w.x;
        spec.y = w.y;
        spec.full_x = 0;
        spec.full_y = 0;
        spec.full_width = w.full_width;
        spec.full_height = w.full_height;
        spec.deep = true;
        if (image->half != nullptr) {
            spec.channelformats.clear();
            for (int c = 0; c < channels; ++c) {
                spec.channelformats.push_back(image->half[c] != 0 ? OIIO::TypeDesc::HALF
                                                                  : OIIO::TypeDesc::FLOAT);
            }
        }
        spec.channelnames.clear();
        for (int c = 0; c < channels; ++c) {
            if (image->names[c] == nullptr) {
                return fail(PO_ERR_INVALID_ARGUMENT, "a NULL channel name");
            }
            spec.channelnames.emplace_back(image->names[c]);
            if (spec.channelnames.back() == "A") spec.alpha_channel = c;
            if (spec.channelnames.back() == "Z") spec.z_channel = c;
        }
        spec.attribute("compression", "zips");
        // No capture date (OpenImageIO's writer stamps one otherwise): the same render
        // writes the same bytes.
        spec.attribute("DateTime", "");
        for (int32_t i = 0; i < string_count; ++i) {
            if (string_names[i] == nullptr || string_values[i] == nullptr) {
                return fail(PO_ERR_INVALID_ARGUMENT, "a NULL attribute");
            }
            spec.attribute(string_names[i], string_values[i]);
        }
        for (int32_t i = 0; i < matrix_count; ++i) {
            if (matrix_names[i] == nullptr) {
                return fail(PO_ERR_INVALID_ARGUMENT, "a NULL attribute name");
            }
            spec.attribute(matrix_names[i], OIIO::TypeMatrix44, matrices + 16 * i);
        }
        OIIO::DeepData deep;
        deep.init(spec);
        deep.set_all_samples(OIIO::cspan<unsigned int>(image->counts, size_t(pixels)));
        const float *v = image->values;
        for (int64_t p = 0; p < pixels; ++p) {
            for (uint32_t s = 0; s < image->counts[p]; ++s) {
                for (int c = 0; c < channels; ++c) {
                    deep.set_deep_value(p, c, int(s), *v++);
                }
            }
        }
        auto out = OIIO::ImageOutput::create("openexr");
        if (!out) {
            return fail(PO_ERR_INTERNAL, "no OpenEXR writer: " + one_line(OIIO::geterror()));
        }
        if (!out->supports("deepdata")) {
            return fail(PO_ERR_UNSUPPORTED, "this OpenImageIO's OpenEXR writer has no deep data");
        }
        if (!out->open(path, spec)) {
            return fail(PO_ERR_NOT_FOUND, one_line(out->geterror()));
        }
        if (!out->write_deep_image(deep)) {
            const std::string why = one_line(out->geterror());
            out->close();
            return fail(PO_ERR_INTERNAL, why);
        }
        if (!out->close()) {
            return fail(PO_ERR_INTERNAL, one_line(out->geterror()));
        }
        return PO_OK;
    });
}

PoStatus po_deep_open(const char *path, PoDeep **out, PoDeepInfo *info) {
    return guarded([&]() -> PoStatus {
        if (path == nullptr || out == nullptr || info == nullptr) {
            return fail(PO_ERR_INVALID_ARGUMENT, "NULL argument to po_deep_open");
        }
        *out = nullptr;
        std::error_code ec;
        if (!std::filesystem::is_regular_file(path, ec)) {
            return fail(PO_ERR_NOT_FOUND, "no such file");
        }
        auto deep = std::make_unique<PoDeep>();
        deep->buf.reset(path);
        if (!deep->buf.read(0, 0, true, OIIO::TypeDesc::FLOAT)) {
            return fail(PO_ERR_CORRUPT, one_line(deep->buf.geterror()));
        }
        if (!deep->buf.deep()) {
            return fail(PO_ERR_UNSUPPORTED, "not a deep image");
        }
        const OIIO::ImageSpec &spec = deep->buf.spec();
        const OIIO::DeepData *data = deep->buf.deepdata();
        info->window = PoDeepWindow{spec.width,  spec.height,     spec.x,
                                    spec.y,      spec.full_width, spec.full_height};
        info->channels = spec.nchannels;
        // The file's own channel types (the buffer holds them as float).
        const OIIO::ImageSpec &native = deep->buf.nativespec();
        info->half_channels = 0;
        for (int c = 0; c < native.nchannels && c < 64; ++c) {
            if (native.channelformat(c) == OIIO::TypeDesc::HALF) {
                info->half_channels |= uint64_t(1) << c;
            }
        }
        info->samples = 0;
        for (int64_t p = 0; p < data->pixels(); ++p) info->samples += data->samples(p);
        *out = deep.release();
        return PO_OK;
    });
}

const char *po_deep_channel_name(const PoDeep *deep, int32_t index) {
    if (deep == nullptr || index < 0 || index >= deep->buf.spec().nchannels) return nullptr;
    return deep->buf.spec().channelnames[size_t(index)].c_str();
}

PoStatus po_deep_read(const PoDeep *deep, uint32_t *counts, size_t count_len, float *values,
                      size_t value_len) {
    return guarded([&]() -> PoStatus {
        if (deep == nullptr || counts == nullptr || (values == nullptr && value_len > 0)) {
            return fail(PO_ERR_INVALID_ARGUMENT, "NULL argument to po_deep_read");
        }
        const OIIO::DeepData *data = deep->buf.deepdata();
        const int channels = deep->buf.spec().nchannels;
        if (count_len != size_t(data->pixels())) {
            return fail(PO_ERR_INVALID_ARGUMENT, "a count buffer of the wrong size");
        }
        size_t n = 0;
        for (int64_t p = 0; p < data->pixels(); ++p) {
            counts[p] = uint32_t(data->samples(p));
            n += size_t(counts[p]) * size_t(channels);
        }
        if (n != value_len) {
            return fail(PO_ERR_INVALID_ARGUMENT, "a value buffer of the wrong size");
        }
        float *v = values;
        for (int64_t p = 0; p < data->pixels(); ++p) {
            for (uint32_t s = 0; s < counts[p]; ++s) {
                for (int c = 0; c < channels; ++c) *v++ = data->deep_value(p, c, int(s));
            }
        }
        return PO_OK;
    });
}

PoStatus po_deep_flatten(const PoDeep *deep, float *pixels, size_t len) {
    return guarded([&]() -> PoStatus {
        if (deep == nullptr || pixels == nullptr) {
            return fail(PO_ERR_INVALID_ARGUMENT, "NULL argument to po_deep_flatten");
        }
        const OIIO::ImageSpec &spec = deep->buf.spec();
        if (len != size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels)) {
            return fail(PO_ERR_INVALID_ARGUMENT, "a pixel buffer of the wrong size");
        }
        OIIO::ImageBuf flat = OIIO::ImageBufAlgo::flatten(deep->buf);
        if (flat.has_error()) {
            return fail(PO_ERR_INTERNAL, one_line(flat.geterror()));
        }
        if (!flat.get_pixels(flat.roi(), OIIO::TypeDesc::FLOAT, pixels)) {
            return fail(PO_ERR_INTERNAL, one_line(flat.geterror()));
        }
        return PO_OK;
    });
}

void po_deep_close(PoDeep *deep) { delete deep; }

} // extern "C"
