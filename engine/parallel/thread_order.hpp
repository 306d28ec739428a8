#pragma once
// Orders that oneTBB makes inside its library (a parallel_for's join, a pipeline's serial
// stages), announced to ThreadSanitizer where they are made: Debian's libtbb is not
// instrumented, so TSan does not see them and reports the accesses they order as races. Outside
// TSan builds these are no-ops. QLIFT_ORDER_BEFORE(p) publishes what this thread did so far on
// the address p; QLIFT_ORDER_AFTER(p) makes what was published on p visible to this thread.
#if defined(__SANITIZE_THREAD__)
#include <sanitizer/tsan_interface.h>
#define QLIFT_ORDER_AFTER(p) __tsan_acquire(const_cast<void*>(static_cast<const volatile void*>(p)))
#define QLIFT_ORDER_BEFORE(p) __tsan_release(const_cast<void*>(static_cast<const volatile void*>(p)))
#else
#define QLIFT_ORDER_AFTER(p) ((void)(p))
#define QLIFT_ORDER_BEFORE(p) ((void)(p))
#endif
