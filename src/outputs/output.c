/* intomo — outputs: a set of files written together, all or nothing. */
#define _XOPEN_SOURCE 700
#include "intomo/outputs/output.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

void intomo_output_set_destroy(intomo_output_set *set) {
  if (!set) return;
  for (size_t i = 0; i < set->count; i++) {
    free(set->paths[i]);
    intomo_bytes_destroy(&set->contents[i]);
  }
  memset(set, 0, sizeof *set);
}

intomo_status intomo_output_set_add(intomo_output_set *set, const char *path,
                                    intomo_bytes *contents, intomo_error *err) {
  intomo_bytes taken = {0};
  if (contents) {
    taken = *contents;
    contents->data = NULL;
    contents->size = 0;
  }
  if (!set || !path || !*path) {
    intomo_bytes_destroy(&taken);
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "an output has no name");
  }
  for (size_t i = 0; i < set->count; i++) {
    if (strcmp(set->paths[i], path) == 0) {
      intomo_bytes_destroy(&taken);
      return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT,
                              "%s: named for two outputs", path);
    }
  }
  char *copy = set->count < INTOMO_OUTPUT_SET_MAX ? strdup(path) : NULL;
  if (!copy) {
    intomo_bytes_destroy(&taken);
    return intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: too many outputs", path);
  }
  set->paths[set->count] = copy;
  set->contents[set->count] = taken;
  set->count++;
  return INTOMO_OK;
}

intomo_status intomo_output_set_commit(const intomo_output_set *set, intomo_error *err) {
  if (!set) return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no outputs given");
  /* SIGINT and SIGTERM wait until every file is in place: an interrupt
   * never leaves a temporary file or half a set. */
  sigset_t interrupt, previous;
  sigemptyset(&interrupt);
  sigaddset(&interrupt, SIGINT);
  sigaddset(&interrupt, SIGTERM);
  sigprocmask(SIG_BLOCK, &interrupt, &previous);
  const intomo_status status =
      intomo_files_write_atomic(set->count, (const char *const *)set->paths, set->contents, err);
  sigprocmask(SIG_SETMASK, &previous, NULL);
  return status;
}

/* --- the output set: files replaced atomically, streams written through --- */

/* One output as it will be written. */
typedef struct output_target {
  const char *path;
  intomo_output_kind kind;
  int fd;                /* a stream's descriptor, else -1 */
  int close_fd;          /* fd was opened here */
  int dir_fd;            /* a file's folder, else -1 */
  char *name;            /* a file's name in that folder (owned) */
  int existed;           /* a file was there */
  struct stat old;       /* that file */
  dev_t dev;             /* what it is, to find two outputs that are one */
  ino_t ino;
  char temporary[NAME_MAX + 1];
  char backup[NAME_MAX + 1];
  int has_temporary, has_backup, renamed;
} output_target;

static int same_inode(const struct stat *a, const struct stat *b) {
  return a->st_dev == b->st_dev && a->st_ino == b->st_ino;
}

/* The folder part of path ("." for a bare name, "/" for the root). */
static char *folder_of(const char *path, const char **name) {
  const char *slash = strrchr(path, '/');
  *name = slash ? slash + 1 : path;
  if (!slash) return strdup(".");
  if (slash == path) return strdup("/");
  return strndup(path, (size_t)(slash - path));
}

/* The folder's descriptor, for openat/renameat: the folder is found once,
 * and the full path's length never matters again. */
static int open_folder(const char *folder) {
#ifdef O_PATH
  return open(folder, O_PATH | O_DIRECTORY | O_CLOEXEC);
#else
  return open(folder, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
#endif
}

/* Another user's file in a sticky folder (/tmp) can be replaced only by its
 * owner, the folder's owner or root. */
static int sticky_refuses(const struct stat *folder, const struct stat *file) {
  const uid_t me = geteuid();
  return (folder->st_mode & S_ISVTX) && me != 0 && file->st_uid != me && folder->st_uid != me;
}

/* A character device or FIFO to write to as a stream; opened with
 * open_streams (a FIFO without blocking: one that no program reads is
 * refused, not waited for), and written with blocking writes once open. */
static intomo_status open_stream(const char *path, const struct stat *st, int open_streams,
                                 output_target *t, intomo_error *err) {
  t->kind = INTOMO_OUTPUT_STREAM;
  if (!open_streams) return INTOMO_OK;
  t->fd = open(path, O_WRONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (t->fd < 0)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", path,
                            S_ISFIFO(st->st_mode) && errno == ENXIO
                                ? "a FIFO that no program is reading"
                                : strerror(errno));
  t->close_fd = 1;
  const int flags = fcntl(t->fd, F_GETFL);
  if (flags >= 0) fcntl(t->fd, F_SETFL, flags & ~O_NONBLOCK);
  return INTOMO_OK;
}

/* What a path that exists (lst: its lstat) is: standard output or standard
 * error, a stream, or a regular file to replace (t->existed; *is_file set,
 * and through a link *resolved the file it leads to, owned by the caller:
 * that file is replaced, the link stays). Anything else is refused. */
static intomo_status resolve_existing(const char *path, int open_streams, const struct stat *lst,
                                      output_target *t, char **resolved, int *is_file,
                                      intomo_error *err) {
  struct stat st, standard;
  if (!S_ISLNK(lst->st_mode)) st = *lst;
  else if (stat(path, &st) != 0)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", path,
                            errno == ENOENT ? "a symbolic link to nothing" : strerror(errno));
  t->dev = st.st_dev;
  t->ino = st.st_ino;
  if (fstat(STDOUT_FILENO, &standard) == 0 && same_inode(&st, &standard)) {
    t->kind = INTOMO_OUTPUT_STDOUT;
    t->fd = STDOUT_FILENO;
    return INTOMO_OK;
  }
  if (S_ISDIR(st.st_mode))
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: is a directory", path);
  if (S_ISBLK(st.st_mode))
    return intomo_error_set(err, INTOMO_ERR_IO,
                            "%s: is a block device (a disk); intomo writes files, standard "
                            "output, character devices and FIFOs only", path);
  if (S_ISSOCK(st.st_mode))
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: is a socket; intomo cannot write to one",
                            path);
  if (fstat(STDERR_FILENO, &standard) == 0 && same_inode(&st, &standard)) {
    t->kind = INTOMO_OUTPUT_STREAM;
    t->fd = STDERR_FILENO;
    return INTOMO_OK;
  }
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode))
    return open_stream(path, &st, open_streams, t, err);
  if (!S_ISREG(st.st_mode))
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: is not a regular file", path);
  t->existed = 1;
  t->old = st;
  *is_file = 1;
  if (S_ISLNK(lst->st_mode)) {
    *resolved = realpath(path, NULL);
    if (!*resolved)
      return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", path, strerror(errno));
  }
  return INTOMO_OK;
}

/* The folder of the file at file_path (path as the user named it) opened
 * into t, with the file's name in it, and whether the file may be written
 * there: the folder writable (unless setuid), another user's file in a
 * sticky folder refused. */
static intomo_status resolve_folder(const char *path, const char *file_path, output_target *t,
                                    intomo_error *err) {
  const char *name;
  char *folder = folder_of(file_path, &name);
  if (folder && *name) t->name = strdup(name);
  if (!folder || !t->name) {
    const int empty = folder != NULL;
    free(folder);
    return empty ? intomo_error_set(err, INTOMO_ERR_IO,
                                    "%s: ends in '/', a folder's name, not a file's", path)
                 : intomo_error_set(err, INTOMO_ERR_NO_MEMORY, "%s: out of memory", path);
  }
  t->dir_fd = open_folder(folder);
  const int saved = errno;
  struct stat dir;
  intomo_status status = INTOMO_OK;
  if (t->dir_fd < 0 || fstat(t->dir_fd, &dir) != 0)
    status = intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", path,
                              t->dir_fd < 0 ? strerror(saved) : strerror(errno));
  else if (access(folder, W_OK | X_OK) != 0 && geteuid() == getuid())
    status = intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s (the folder %s)", path,
                              strerror(errno), folder);
  else if (t->existed && sticky_refuses(&dir, &t->old))
    status = intomo_error_set(err, INTOMO_ERR_IO,
                              "%s: cannot write: another user's file in a sticky folder (only its "
                              "owner may replace it)", path);
  if (!t->existed) {
    t->dev = dir.st_dev;
    t->ino = dir.st_ino;
  }
  free(folder);
  return status;
}

/* Works out how path is written (intomo_output_kind) into *t. With
 * open_streams, a stream is opened too. */
static intomo_status resolve_target(const char *path, int open_streams, output_target *t,
                                    intomo_error *err) {
  memset(t, 0, sizeof *t);
  t->path = path;
  t->fd = -1;
  t->dir_fd = -1;
  if (strcmp(path, "-") == 0) {
    struct stat standard;
    t->kind = INTOMO_OUTPUT_STDOUT;
    t->fd = STDOUT_FILENO;
    if (fstat(STDOUT_FILENO, &standard) == 0) {
      t->dev = standard.st_dev;
      t->ino = standard.st_ino;
    }
    return INTOMO_OK;
  }
  struct stat lst;
  const int exists = lstat(path, &lst) == 0;
  if (!exists && errno != ENOENT)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", path, strerror(errno));
  char *resolved = NULL; /* a link's file */
  if (exists) {
    int is_file = 0;
    const intomo_status status =
        resolve_existing(path, open_streams, &lst, t, &resolved, &is_file, err);
    if (status != INTOMO_OK || !is_file) return status;
  }
  t->kind = INTOMO_OUTPUT_FILE;
  const intomo_status status = resolve_folder(path, resolved ? resolved : path, t, err);
  free(resolved);
  return status;
}

static void release_target(output_target *t) {
  if (t->has_temporary) unlinkat(t->dir_fd, t->temporary, 0);
  if (t->has_backup) unlinkat(t->dir_fd, t->backup, 0);
  if (t->close_fd && t->fd >= 0) close(t->fd);
  if (t->dir_fd >= 0) close(t->dir_fd);
  free(t->name);
  memset(t, 0, sizeof *t);
  t->fd = t->dir_fd = -1;
}

/* Two targets that are one file or one stream. */
static int same_target(const output_target *a, const output_target *b) {
  if (a->kind != b->kind) return 0;
  if (a->kind == INTOMO_OUTPUT_STDOUT) return 1;
  if (a->dev != b->dev || a->ino != b->ino) return 0;
  /* A new file: the same name in the same folder. */
  return a->kind != INTOMO_OUTPUT_FILE || a->existed ||
         (b->name && a->name && strcmp(a->name, b->name) == 0);
}

/* A hidden name beside the file, unused, made by make(dir_fd, hidden,
 * arg) (which fails with EEXIST when the name is taken):
 * ".NAME.intomo-XXXXXX", NAME cut (between UTF-8 characters) so that the
 * whole stays a legal file name however long NAME is. Returns what make
 * returned (-1 with errno set on failure). */
static int make_hidden(int dir_fd, const char *name, char out[NAME_MAX + 1],
                       int (*make)(int dir_fd, const char *hidden, const void *arg),
                       const void *arg) {
  static const char letters[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  /* atomic: two threads of one program may write their sets at once */
  static atomic_ulong counter = 0;
  size_t keep = strlen(name);
  const size_t room = NAME_MAX - (sizeof ".." - 1) - (sizeof "intomo-XXXXXX" - 1);
  if (keep > room) {
    keep = room;
    while (keep > 0 && ((unsigned char)name[keep] & 0xC0) == 0x80) keep--;
  }
  struct timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  const unsigned long serial = atomic_fetch_add(&counter, 1);
  unsigned long state = (unsigned long)now.tv_nsec ^ ((unsigned long)now.tv_sec << 20) ^
                        ((unsigned long)getpid() << 8) ^ (serial * 2654435761ul);
  for (int attempt = 0; attempt < 1000; attempt++) {
    char suffix[7];
    for (int k = 0; k < 6; k++) {
      state = state * 6364136223846793005ul + 1442695040888963407ul;
      suffix[k] = letters[(state >> 33) % (sizeof letters - 1)];
    }
    suffix[6] = '\0';
    snprintf(out, NAME_MAX + 1, ".%.*s.intomo-%s", (int)keep, name, suffix);
    const int made = make(dir_fd, out, arg);
    if (made >= 0 || errno != EEXIST) return made;
  }
  errno = EEXIST;
  return -1;
}

static int open_new(int dir_fd, const char *hidden, const void *arg) {
  (void)arg;
  return openat(dir_fd, hidden, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
}

static int link_new(int dir_fd, const char *hidden, const void *existing) {
  return linkat(dir_fd, (const char *)existing, dir_fd, hidden, 0);
}

/* A hidden name beside the file, created empty with O_EXCL; the open
 * descriptor, or -1 with errno set. */
static int create_hidden(int dir_fd, const char *name, char out[NAME_MAX + 1]) {
  return make_hidden(dir_fd, name, out, open_new, NULL);
}

/* Writes all of bytes to fd (EINTR and a full non-blocking stream waited
 * out); 0, or -1 with errno set. */
static int write_all(int fd, const intomo_bytes *bytes) {
  size_t done = 0;
  while (done < bytes->size) {
    const ssize_t n = write(fd, bytes->data + done, bytes->size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      struct pollfd wait_for = {fd, POLLOUT, 0};
      poll(&wait_for, 1, -1);
      continue;
    }
    if (n <= 0) {
      if (n == 0) errno = EIO;
      return -1;
    }
    done += (size_t)n;
  }
  return 0;
}

/* The file's new content in a temporary beside it, with the old file's mode
 * (and, for root, its owner). */
static intomo_status write_temporary(output_target *t, const intomo_bytes *bytes,
                                     intomo_error *err) {
  const int fd = create_hidden(t->dir_fd, t->name, t->temporary);
  if (fd < 0)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", t->path, strerror(errno));
  t->has_temporary = 1;
  int ok = fchmod(fd, t->existed ? (t->old.st_mode & 07777) : 0644) == 0;
  if (ok && t->existed && geteuid() == 0 && fchown(fd, t->old.st_uid, t->old.st_gid) != 0) {
    /* Best effort: the file is root's then, as any file root writes. */
  }
  ok = ok && write_all(fd, bytes) == 0;
  int saved = errno;
  if (close(fd) != 0 && ok) {
    saved = errno;
    ok = 0;
  }
  if (!ok)
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", t->path,
                            saved ? strerror(saved) : "short write");
  return INTOMO_OK;
}

/* Puts the temporary in the file's place, the old file (if any) kept under a
 * second hidden name until the whole set is written: a hard link (the file
 * never goes missing), or, where links cannot be made, the old file renamed
 * away just before. */
static intomo_status replace_file(output_target *t, intomo_error *err) {
  if (t->existed) {
    /* a second name for the old file, made by linkat itself (EEXIST: the
     * name is taken, another is tried) */
    if (make_hidden(t->dir_fd, t->name, t->backup, link_new, t->name) == 0) {
      t->has_backup = 1;
    } else {
      const int placeholder = create_hidden(t->dir_fd, t->name, t->backup);
      if (placeholder < 0)
        return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", t->path,
                                strerror(errno));
      close(placeholder);
      t->has_backup = 1;
      if (renameat(t->dir_fd, t->name, t->dir_fd, t->backup) != 0)
        return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", t->path,
                                strerror(errno));
    }
  }
  if (renameat(t->dir_fd, t->temporary, t->dir_fd, t->name) != 0) {
    const int saved = errno;
    /* The old file back where it was, if it was moved away. */
    struct stat now;
    if (t->existed && fstatat(t->dir_fd, t->name, &now, AT_SYMLINK_NOFOLLOW) != 0)
      renameat(t->dir_fd, t->backup, t->dir_fd, t->name);
    return intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s", t->path, strerror(saved));
  }
  t->has_temporary = 0;
  t->renamed = 1;
  return INTOMO_OK;
}

/* Undoes replace_file: the old file back, or the new one removed. 0 when
 * that worked. */
static int put_back(output_target *t) {
  if (!t->renamed) return 0;
  t->renamed = 0;
  if (!t->existed) return unlinkat(t->dir_fd, t->name, 0);
  if (renameat(t->dir_fd, t->backup, t->dir_fd, t->name) != 0) return -1;
  t->has_backup = 0;
  return 0;
}

intomo_status intomo_output_check(const char *path, intomo_output_kind *kind, intomo_error *err) {
  if (!path || !*path)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "an output has no name");
  output_target t;
  const intomo_status status = resolve_target(path, 0, &t, err);
  if (status == INTOMO_OK && kind) *kind = t.kind;
  release_target(&t);
  return status;
}

intomo_status intomo_files_write_atomic(size_t count, const char *const *paths,
                                        const intomo_bytes *contents, intomo_error *err) {
  if (count == 0) return INTOMO_OK;
  if (!paths || !contents || count > INTOMO_OUTPUT_SET_MAX)
    return intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "no files to write");
  output_target targets[INTOMO_OUTPUT_SET_MAX];
  size_t resolved = 0;
  intomo_status status = INTOMO_OK;
  /* 1. Every target: what it is, its folder, its permission; streams open. */
  for (size_t i = 0; i < count && status == INTOMO_OK; i++) {
    if (!paths[i] || !*paths[i] || (!contents[i].data && contents[i].size)) {
      status = intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "an output has no name or data");
      break;
    }
    status = resolve_target(paths[i], 1, &targets[i], err);
    resolved = i + 1;
    for (size_t j = 0; status == INTOMO_OK && j < i; j++)
      if (same_target(&targets[i], &targets[j]))
        status = intomo_error_set(err, INTOMO_ERR_INVALID_ARGUMENT, "%s: %s as %s", paths[i],
                                  targets[i].kind == INTOMO_OUTPUT_STDOUT
                                      ? "goes to standard output"
                                      : "is the same file",
                                  paths[j]);
  }
  /* 2. Every file's new content complete beside it. */
  for (size_t i = 0; i < count && status == INTOMO_OK; i++)
    if (targets[i].kind == INTOMO_OUTPUT_FILE)
      status = write_temporary(&targets[i], &contents[i], err);
  /* 3. The files into place; 4. then the streams. */
  for (size_t i = 0; i < count && status == INTOMO_OK; i++)
    if (targets[i].kind == INTOMO_OUTPUT_FILE) status = replace_file(&targets[i], err);
  if (status == INTOMO_OK) fflush(stdout);
  for (size_t i = 0; i < count && status == INTOMO_OK; i++) {
    if (targets[i].kind == INTOMO_OUTPUT_FILE) continue;
    if (write_all(targets[i].fd, &contents[i]) != 0)
      status = intomo_error_set(err, INTOMO_ERR_IO, "%s: cannot write: %s",
                                targets[i].kind == INTOMO_OUTPUT_STDOUT ? "standard output"
                                                                        : paths[i],
                                strerror(errno));
  }
  /* A failure: the files already in place put back. */
  if (status != INTOMO_OK) {
    for (size_t i = resolved; i-- > 0;) {
      if (targets[i].kind == INTOMO_OUTPUT_FILE && put_back(&targets[i]) != 0) {
        if (err) {
          intomo_error kept = *err;
          intomo_error_set(err, status, "%s; and %s could not be put back (the old file is %s)",
                           kept.message, paths[i], targets[i].backup);
        }
        targets[i].has_backup = 0; /* kept, for the user */
      }
    }
  }
  for (size_t i = 0; i < resolved; i++) release_target(&targets[i]);
  return status;
}
