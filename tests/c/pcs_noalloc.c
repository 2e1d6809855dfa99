/*
 * pcs_noalloc.c - interposed heap allocator for the no-allocation check
 * (glibc only; linked into pcs_<backend>_noalloc, never into the library).
 *
 * Defines malloc, calloc, realloc and free in the executable, which take
 * precedence over libc's for every shared object (ELF symbol
 * interposition), forwarding to glibc's __libc_* implementations.  While
 * pcs_noalloc_armed is non-zero every call is counted.
 */
#include <stddef.h>

extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *ptr, size_t size);
extern void __libc_free(void *ptr);

void *malloc(size_t size);
void *calloc(size_t n, size_t size);
void *realloc(void *ptr, size_t size);
void free(void *ptr);

volatile int pcs_noalloc_armed = 0;
volatile long pcs_noalloc_calls = 0;

void *malloc(size_t size)
{
    if (pcs_noalloc_armed) {
        pcs_noalloc_calls++;
    }
    return __libc_malloc(size);
}

void *calloc(size_t n, size_t size)
{
    if (pcs_noalloc_armed) {
        pcs_noalloc_calls++;
    }
    return __libc_calloc(n, size);
}

void *realloc(void *ptr, size_t size)
{
    if (pcs_noalloc_armed) {
        pcs_noalloc_calls++;
    }
    return __libc_realloc(ptr, size);
}

void free(void *ptr)
{
    if (pcs_noalloc_armed && ptr != NULL) {
        pcs_noalloc_calls++;
    }
    __libc_free(ptr);
}
