/*
 * plume_oiio.h: the C interface of plume's C++17 shim over OpenImageIO 2.4 (Debian's
 * libopenimageio-dev): open an image in any format OpenImageIO has a reader for, tell its
 * size, channels and colour space, and read its first subimage as 32-bit floats.
 *
 * Every function that can fail returns a PoStatus. On anything but PO_OK, po_last_error()
 * returns a message for the calling thread (valid until that thread's next shim call). No
 * C++ exception ever leaves the shim.
 *
 * Thread-safety: distinct PoImage handles may be used from distinct threads at once; one
 * handle is not thread-safe.
 */
#ifndef PLUME_OIIO_H
#define PLUME_OIIO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Outcome of a shim call. */
typedef enum PoStatus {
    PO_OK = 0,
    /** The path does not exist, is not a regular file or cannot be opened for reading. */
    PO_ERR_NOT_FOUND = 1,
    /** The file has zero bytes. */
    PO_ERR_EMPTY = 2,
    /** No OpenImageIO reader recognises the file (a foreign format). */
    PO_ERR_NOT_IMAGE = 3,
    /** A reader recognised the file but failed on it: truncated or damaged. */
    PO_ERR_CORRUPT = 4,
    /** The image is of a kind plume does not read: deep, a volume (depth > 1), no pixels. */
    PO_ERR_UNSUPPORTED = 5,
    /** A NULL pointer, a buffer of the wrong size or another bad argument. */
    PO_ERR_INVALID_ARGUMENT = 6,
    /** Anything else OpenImageIO or the C++ runtime threw (out of memory, ...). */
    PO_ERR_INTERNAL = 7
} PoStatus;

/** What an opened image holds (its first subimage, full resolution). */
typedef struct PoImageInfo {
    int32_t width;
    int32_t height;
    int32_t channels;
    /** 1 when the file stores floating-point pixels (half, float, double), else 0. */
    int32_t is_float;
    /** Bits per channel as stored (8, 16, 32, ...). */
    int32_t bits;
} PoImageInfo;

/** An open image. */
typedef struct PoImage PoImage;

/** The message of the calling thread's last failed call ("" if none). */
const char *po_last_error(void);

/** Opens `path` and fills `info`; `*out` is a handle to close with po_image_close. */
PoStatus po_image_open(const char *path, PoImage **out, PoImageInfo *info);

/** The reader's format name ("openexr", "hdr", "png", ...). Valid while the handle is. */
const char *po_image_format(const PoImage *image);

/** The colour space OpenImageIO gives the pixels ("sRGB", "linear", ...; "" if none). */
const char *po_image_colorspace(const PoImage *image);

/** The name of channel `index` ("R", "G", ...); NULL when out of range. */
const char *po_image_channel_name(const PoImage *image, int32_t index);

/**
 * Reads every channel of every pixel as float, interleaved, rows from the top: `count`
 * must be width × height × channels.
 */
PoStatus po_image_read(PoImage *image, float *pixels, size_t count);

/** Closes a handle (NULL is allowed). */
void po_image_close(PoImage *image);

/**
 * A deep image's windows: `width × height` pixels of a data window whose top-left pixel is
 * (`x`, `y`) in a display window of `full_width × full_height` from (0, 0).
 */
typedef struct PoDeepWindow {
    int32_t width;
    int32_t height;
    int32_t x;
    int32_t y;
    int32_t full_width;
    int32_t full_height;
} PoDeepWindow;

/**
 * A deep image: the pixels of `window`, `channels` channels named `names`, stored in the
 * file as 16-bit half where `half[c]` is nonzero and as 32-bit float elsewhere (`half`
 * NULL: every channel float); pixel `p` (rows from the top) has `counts[p]` samples, and
 * `values` holds every sample's channels interleaved, pixel after pixel, a pixel's samples
 * in order: `value_count` floats, the counts' sum times `channels`.
 */
typedef struct PoDeepImage {
    PoDeepWindow window;
    int32_t channels;
    const char *const *names;
    const uint8_t *half;
    const uint32_t *counts;
    const float *values;
    size_t value_count;
} PoDeepImage;

/**
 * Writes `image` to `path` as a deep scanline OpenEXR (ZIPS-compressed), whatever the
 * path's extension, with `string_count` string attributes (`string_names[i]` =
 * `string_values[i]`) and `matrix_count` 4×4 float matrix attributes (`matrix_names[i]`,
 * the 16 floats from `matrices + 16 i`, row-major).
 */
PoStatus po_deep_write(const char *path, const PoDeepImage *image, const char *const *string_names,
                       const char *const *string_values, int32_t string_count,
                       const char *const *matrix_names, const float *matrices,
                       int32_t matrix_count);

/** What an opened deep image holds. */
typedef struct PoDeepInfo {
    PoDeepWindow window;
    int32_t channels;
    /** The samples over all pixels. */
    uint64_t samples;
    /** Bit `c` set: channel `c` (of the first 64) is stored as 16-bit half. */
    uint64_t half_channels;
} PoDeepInfo;

/** An open deep image, its samples read. */
typedef struct PoDeep PoDeep;

/** Opens the deep image at `path` and reads its samples; a flat image is PO_ERR_UNSUPPORTED. */
PoStatus po_deep_open(const char *path, PoDeep **out, PoDeepInfo *info);

/** The name of channel `index`; NULL when out of range. */
const char *po_deep_channel_name(const PoDeep *deep, int32_t index);

/**
 * Every pixel's sample count (`count_len` = width × height) and every sample's channels as
 * float (`value_len` = samples × channels), laid out as in PoDeepImage.
 */
PoStatus po_deep_read(const PoDeep *deep, uint32_t *counts, size_t count_len, float *values,
                      size_t value_len);

/**
 * The image flattened by OpenImageIO (ImageBufAlgo::flatten: its samples composited front
 * to back): every channel of every pixel, interleaved, `len` = width × height × channels.
 */
PoStatus po_deep_flatten(const PoDeep *deep, float *pixels, size_t len);

/** Closes a deep image (NULL is allowed). */
void po_deep_close(PoDeep *deep);

#ifdef __cplusplus
}
#endif

#endif
