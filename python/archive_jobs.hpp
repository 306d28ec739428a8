#pragma once
// qlift.import_bvh, qlift.export_bvh (python/archive_jobs.cpp), registered by the module.

#include <pybind11/pybind11.h>

void add_archive_jobs(pybind11::module_& m);
