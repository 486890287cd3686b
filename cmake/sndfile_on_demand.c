// libsndfile loaded on first use, for the programs built here
// (INTOMO_SNDFILE_ON_DEMAND, CMakeLists.txt; docs/performance.md, "Startup
// (issue 22)"). libsndfile links seven codec libraries (FLAC, Vorbis, Opus,
// Ogg, mpg123, LAME): named in the program, the dynamic loader maps all
// eight before main whatever the command, about a third of what
// `intomo --version` cost once the other libraries were linked static.
// These functions take the place of libsndfile's on the link line: the
// first call opens the library (INTOMO_SNDFILE_SONAME, the soname of the
// libsndfile found at configure time) and every call goes to libsndfile's
// own function of that name.
//
// Only the functions libintomo calls are here: a new sf_ call in src/ is an
// undefined reference at link time until its forwarder is added below.
// When the library cannot be loaded, sf_open and sf_open_virtual return NULL
// and sf_strerror(NULL) says why, so the caller's one-line error names it;
// the other functions are only called with a SNDFILE that an open returned.
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include <sndfile.h>

#ifndef INTOMO_SNDFILE_SONAME
#error "INTOMO_SNDFILE_SONAME (the soname of libsndfile) must be defined"
#endif

// libsndfile's functions, once loaded (all NULL when it could not be), typed
// from sndfile.h's declarations (__typeof__), as src/audio/capture.c does
// for PortAudio.
#define SNDFILE_FUNCTIONS(X)                                                                     \
  X(sf_open) X(sf_open_virtual) X(sf_error) X(sf_strerror) X(sf_command) X(sf_seek)              \
  X(sf_readf_float) X(sf_readf_short) X(sf_write_short) X(sf_close)

static struct {
#define POINTER(name) __typeof__(&name) name;
  SNDFILE_FUNCTIONS(POINTER)
#undef POINTER
} sndfile;
static char load_error[512];
static pthread_once_t load_once = PTHREAD_ONCE_INIT;

static void load_sndfile(void) {
  void *library = dlopen(INTOMO_SNDFILE_SONAME, RTLD_NOW | RTLD_LOCAL);
  if (!library) {
    // (dlerror's reason names the file.)
    snprintf(load_error, sizeof load_error, "cannot load libsndfile: %s", dlerror());
    return;
  }
#define LOOK_UP(name)                                                                            \
  {                                                                                              \
    void *symbol = dlsym(library, #name);                                                        \
    memcpy(&sndfile.name, &symbol, sizeof symbol);                                               \
  }                                                                                              \
  if (!sndfile.name) {                                                                           \
    snprintf(load_error, sizeof load_error, "%s has no " #name, INTOMO_SNDFILE_SONAME);          \
    sndfile.sf_open = NULL;                                                                      \
    return;                                                                                      \
  }
  SNDFILE_FUNCTIONS(LOOK_UP)
#undef LOOK_UP
}

// True when libsndfile's functions are there to call.
static int loaded(void) {
  pthread_once(&load_once, load_sndfile);
  return sndfile.sf_open != NULL;
}

SNDFILE *sf_open(const char *path, int mode, SF_INFO *info) {
  return loaded() ? sndfile.sf_open(path, mode, info) : NULL;
}

SNDFILE *sf_open_virtual(SF_VIRTUAL_IO *io, int mode, SF_INFO *info, void *user_data) {
  return loaded() ? sndfile.sf_open_virtual(io, mode, info, user_data) : NULL;
}

int sf_error(SNDFILE *file) { return loaded() ? sndfile.sf_error(file) : SF_ERR_SYSTEM; }

const char *sf_strerror(SNDFILE *file) { return loaded() ? sndfile.sf_strerror(file) : load_error; }

int sf_command(SNDFILE *file, int command, void *data, int data_size) {
  return loaded() ? sndfile.sf_command(file, command, data, data_size) : 0;
}

sf_count_t sf_seek(SNDFILE *file, sf_count_t frames, int whence) {
  return loaded() ? sndfile.sf_seek(file, frames, whence) : -1;
}

sf_count_t sf_readf_float(SNDFILE *file, float *frames, sf_count_t frame_count) {
  return loaded() ? sndfile.sf_readf_float(file, frames, frame_count) : 0;
}

sf_count_t sf_readf_short(SNDFILE *file, short *frames, sf_count_t frame_count) {
  return loaded() ? sndfile.sf_readf_short(file, frames, frame_count) : 0;
}

sf_count_t sf_write_short(SNDFILE *file, const short *samples, sf_count_t sample_count) {
  return loaded() ? sndfile.sf_write_short(file, samples, sample_count) : 0;
}

int sf_close(SNDFILE *file) { return loaded() ? sndfile.sf_close(file) : 0; }
