/*
 * A host renderer's use of libplume: an orthographic transmittance image of a volume,
 * rendered by ratio tracking through plume's kd-tree of majorants, rows shared among
 * POSIX threads that all query the same volume handle.
 *
 *   transmittance ASSET OUT.pfm [WIDTH HEIGHT THREADS SPP SIGMA_T]
 *
 * Rays run along +y (the side view of a Blender/Mantaflow cache, z up). Pixel (i, j)
 * draws its random numbers from PCG32 seeded (SEED, stream j*WIDTH + i), so the image is
 * reproducible and independent of the thread count. Writes a PFM (little-endian floats,
 * bottom row first).
 *
 * Build: cc -std=c11 transmittance.c $(pkg-config --cflags --libs plume) -lpthread
 */
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plume.h"

#define SEED 7u

typedef struct {
    const PlumeVolume *volume;
    float lo[3], hi[3];
    int width, height, threads, spp;
    float sigma_t;
    float *image;
    int thread;
    PlumeStatus status;
    char error[512];
} Job;

static void *render_rows(void *arg) {
    Job *job = (Job *)arg;
    PlumeMedium medium = {job->sigma_t, {1.0f, 0.0f}};
    for (int j = job->thread; j < job->height; j += job->threads) {
        for (int i = 0; i < job->width; ++i) {
            float x = job->lo[0] + ((float)i + 0.5f) / (float)job->width * (job->hi[0] - job->lo[0]);
            float z = job->hi[2] - ((float)j + 0.5f) / (float)job->height * (job->hi[2] - job->lo[2]);
            PlumeRay ray = {{x, job->lo[1] - 1.0f, z}, {0.0f, 1.0f, 0.0f}, 0.0f, 1.0e30f, 0.0f};
            PlumeRandom rng;
            PlumeStatus s = plume_random_seed(&rng, SEED, (uint64_t)j * (uint64_t)job->width + (uint64_t)i);
            float sum = 0.0f;
            for (int k = 0; s == PLUME_STATUS_OK && k < job->spp; ++k) {
                PlumeEstimate e;
                s = plume_transmittance(job->volume, PLUME_STRUCTURE_KDTREE, PLUME_ESTIMATOR_RATIO,
                                        &medium, &ray, &rng, &e);
                sum += e.value;
            }
            if (s != PLUME_STATUS_OK) {
                job->status = s;
                snprintf(job->error, sizeof job->error, "%s", plume_last_error());
                return NULL;
            }
            job->image[(size_t)j * (size_t)job->width + (size_t)i] = sum / (float)job->spp;
        }
    }
    return NULL;
}

static int write_pfm(const char *path, const float *image, int width, int height) {
    FILE *f = fopen(path, "wb");
    if (!f) {
        fprintf(stderr, "transmittance: %s: %s\n", path, strerror(errno));
        return 1;
    }
    fprintf(f, "Pf\n%d %d\n-1.0\n", width, height);
    for (int j = height - 1; j >= 0; --j)
        fwrite(image + (size_t)j * (size_t)width, sizeof(float), (size_t)width, f);
    return fclose(f) == 0 ? 0 : 1;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s ASSET OUT.pfm [WIDTH HEIGHT THREADS SPP SIGMA_T]\n", argv[0]);
        return 2;
    }
    int width = argc > 3 ? atoi(argv[3]) : 96;
    int height = argc > 4 ? atoi(argv[4]) : 160;
    int threads = argc > 5 ? atoi(argv[5]) : 4;
    int spp = argc > 6 ? atoi(argv[6]) : 16;
    float sigma_t = argc > 7 ? (float)atof(argv[7]) : 20.0f;
    if (width < 1 || height < 1 || threads < 1 || threads > 64 || spp < 1) {
        fprintf(stderr, "transmittance: bad WIDTH, HEIGHT, THREADS or SPP\n");
        return 2;
    }
    if (plume_version() / 100 != PLUME_VERSION / 100) {
        fprintf(stderr, "transmittance: built against plume %d.%d, linked %s\n", PLUME_VERSION_MAJOR,
                PLUME_VERSION_MINOR, plume_version_string());
        return 1;
    }

    PlumeVolume *volume = NULL;
    if (plume_volume_open(argv[1], &volume) != PLUME_STATUS_OK) {
        fprintf(stderr, "transmittance: %s\n", plume_last_error());
        return 1;
    }
    PlumeVolumeInfo info;
    if (plume_volume_info(volume, &info) != PLUME_STATUS_OK) {
        fprintf(stderr, "transmittance: %s\n", plume_last_error());
        plume_volume_release(volume);
        return 1;
    }

    float *image = calloc((size_t)width * (size_t)height, sizeof(float));
    Job *jobs = calloc((size_t)threads, sizeof(Job));
    pthread_t *ids = calloc((size_t)threads, sizeof(pthread_t));
    if (!image || !jobs || !ids) {
        fprintf(stderr, "transmittance: out of memory\n");
        return 1;
    }
    for (int t = 0; t < threads; ++t) {
        Job *job = &jobs[t];
        job->volume = volume;
        memcpy(job->lo, info.world_min, sizeof job->lo);
        memcpy(job->hi, info.world_max, sizeof job->hi);
        job->width = width;
        job->height = height;
        job->threads = threads;
        job->spp = spp;
        job->sigma_t = sigma_t;
        job->image = image;
        job->thread = t;
        job->status = PLUME_STATUS_OK;
        if (pthread_create(&ids[t], NULL, render_rows, job) != 0) {
            fprintf(stderr, "transmittance: cannot start thread %d\n", t);
            return 1;
        }
    }
    int failed = 0;
    for (int t = 0; t < threads; ++t) {
        pthread_join(ids[t], NULL);
        if (jobs[t].status != PLUME_STATUS_OK) {
            fprintf(stderr, "transmittance: thread %d: %s\n", t, jobs[t].error);
            failed = 1;
        }
    }
    double mean = 0.0;
    for (size_t p = 0; p < (size_t)width * (size_t)height; ++p) mean += image[p];
    mean /= (double)width * (double)height;
    if (!failed) failed = write_pfm(argv[2], image, width, height);
    if (!failed)
        printf("transmittance: %dx%d, %d spp, %d threads, mean transmittance %.4f -> %s\n", width,
               height, spp, threads, mean, argv[2]);
    free(image);
    free(jobs);
    free(ids);
    plume_volume_release(volume);
    return failed;
}
