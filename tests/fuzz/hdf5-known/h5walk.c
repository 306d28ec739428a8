/* h5walk: a pure-HDF5 reader (no qlift code) that shows the files in this folder break libhdf5
 * itself. It opens FILE read-only, then for every object reachable by name opens it and reads
 * every attribute in its own stored type (variable-length strings included), as any reader does.
 *
 *   clang -g -fsanitize=address h5walk.c $(pkg-config --cflags --libs hdf5) -o h5walk
 *   ./h5walk FILE            (Debian: pkg-config name hdf5, or -I/usr/include/hdf5/serial -lhdf5_serial)
 */
#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>

static herr_t read_attr(hid_t obj, const char *name, const H5A_info_t *info, void *unused) {
    (void)info; (void)unused;
    hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
    if (a < 0) return 0;
    hid_t t = H5Aget_type(a), s = H5Aget_space(a);
    hssize_t n = H5Sget_simple_extent_npoints(s);
    size_t size = H5Tget_size(t);
    if (n > 0 && n < 1024 && size > 0 && size < 4096) {
        void *buf = calloc((size_t)n, size);
        if (H5Aread(a, t, buf) >= 0) H5Dvlen_reclaim(t, s, H5P_DEFAULT, buf);
        free(buf);
    }
    H5Sclose(s); H5Tclose(t); H5Aclose(a);
    return 0;
}

static herr_t visit(hid_t loc, const char *name, const H5L_info_t *info, void *unused) {
    (void)info; (void)unused;
    hid_t o = H5Oopen(loc, name, H5P_DEFAULT);
    if (o >= 0) {
        hsize_t idx = 0;
        H5Aiterate2(o, H5_INDEX_NAME, H5_ITER_INC, &idx, read_attr, NULL);
        H5Aexists(o, "frame_rate");
        H5Oclose(o);
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 2) { fprintf(stderr, "usage: h5walk FILE\n"); return 2; }
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t f = H5Fopen(argv[1], H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) { printf("H5Fopen failed (a clean refusal)\n"); return 0; }
    hsize_t idx = 0;
    H5Aiterate2(f, H5_INDEX_NAME, H5_ITER_INC, &idx, read_attr, NULL);
    H5Lvisit(f, H5_INDEX_NAME, H5_ITER_INC, visit, NULL);
    H5Fclose(f);
    printf("walked without crashing\n");
    return 0;
}
