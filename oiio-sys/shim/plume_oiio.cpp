// plume_oiio.cpp: plume's C++17 shim over OpenImageIO 2.4. See plume_oiio.h for the
// contract: every entry point catches every exception and reports through PoStatus and a
// per-thread message.

#include "plume_oiio.h"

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

} // extern "C"
