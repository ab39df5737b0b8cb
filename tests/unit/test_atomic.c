/* test_atomic.c - output files that appear whole or not at all. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../../formats/formats.h"
#include "check.h"

static char tmpdir[256];
/* 1: named temps (elm_atomic_use_tmpfile(0), the fallback), 0: O_TMPFILE
 * where the file system has it (then no temp has a name before commit). */
static int named = 1;

static const char *tpath(const char *name)
{
    static char buf[8][512];
    static int k;
    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

/* Number of entries of dir (without . and ..); temps counts the
 * ".*.tmp" ones. */
static int count_entries(const char *dir, int *temps)
{
    DIR *d = opendir(dir);
    int n = 0, t = 0;
    if (!d)
        return -1;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        n++;
        size_t len = strlen(e->d_name);
        if (e->d_name[0] == '.' && len > 4 && strcmp(e->d_name + len - 4, ".tmp") == 0)
            t++;
    }
    closedir(d);
    if (temps)
        *temps = t;
    return n;
}

static void put_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    fputs(text, f);
    fclose(f);
}

static int file_is(const char *path, const char *text)
{
    char buf[256] = "";
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    return strcmp(buf, text) == 0;
}

static int write_str(int fd, const char *s)
{
    return write(fd, s, strlen(s)) == (ssize_t)strlen(s);
}

static void test_basic(void)
{
    elm_error err = { 0 };
    elm_atomic *a = NULL;
    int fd = -1, temps = 0;
    elm_status st = elm_atomic_open(tpath("out.exr"), &a, &fd, &err);
    CHECK_MSG(st == ELM_OK && a && fd >= 0, "open: %s", err.message);
    /* the temp exists before anything is written (unnamed with O_TMPFILE);
     * the target does not */
    CHECK(elm_atomic_is_anonymous(a) == !named);
    CHECK(count_entries(tmpdir, &temps) == named && temps == named);
    CHECK(access(tpath("out.exr"), F_OK) != 0);
    CHECK(write_str(fd, "new"));
    st = elm_atomic_commit(a, &err);
    CHECK_MSG(st == ELM_OK, "commit: %s", err.message);
    CHECK(file_is(tpath("out.exr"), "new"));
    CHECK(count_entries(tmpdir, &temps) == 1 && temps == 0);

    /* mode: 0666 less the umask, like any new file */
    mode_t mask = umask(022);
    umask(mask);
    struct stat sb;
    CHECK(stat(tpath("out.exr"), &sb) == 0 && (sb.st_mode & 0777) == (0666 & ~mask));

    /* commit replaces an existing file */
    st = elm_atomic_open(tpath("out.exr"), &a, &fd, &err);
    CHECK_MSG(st == ELM_OK, "%s", err.message);
    CHECK(file_is(tpath("out.exr"), "new"));      /* untouched until commit */
    CHECK(write_str(fd, "newer"));
    CHECK(elm_atomic_commit(a, &err) == ELM_OK);
    CHECK(file_is(tpath("out.exr"), "newer"));

    /* abort leaves nothing, and the old file stays */
    st = elm_atomic_open(tpath("out.exr"), &a, &fd, &err);
    CHECK(st == ELM_OK);
    CHECK(write_str(fd, "half-writ"));
    elm_atomic_abort(a);
    CHECK(file_is(tpath("out.exr"), "newer"));
    CHECK(count_entries(tmpdir, &temps) == 1 && temps == 0);
    elm_atomic_abort(NULL);

    /* a bare file name: the temp goes into the current directory */
    char cwd[4096];
    CHECK(getcwd(cwd, sizeof cwd) != NULL);
    CHECK(chdir(tmpdir) == 0);
    st = elm_atomic_open("bare.png", &a, &fd, &err);
    CHECK_MSG(st == ELM_OK, "%s", err.message);
    CHECK(write_str(fd, "bare"));
    CHECK(elm_atomic_commit(a, &err) == ELM_OK);
    CHECK(file_is("bare.png", "bare"));
    CHECK(chdir(cwd) == 0);
    unlink(tpath("bare.png"));
    unlink(tpath("out.exr"));
}

static void test_symlink(void)
{
    elm_error err = { 0 };
    elm_atomic *a;
    int fd;
    put_file(tpath("target.txt"), "T");
    CHECK(symlink("target.txt", tpath("link.exr")) == 0);
    CHECK(elm_atomic_open(tpath("link.exr"), &a, &fd, &err) == ELM_OK);
    CHECK(write_str(fd, "via-link"));
    CHECK(elm_atomic_commit(a, &err) == ELM_OK);
    struct stat sb;
    CHECK(lstat(tpath("link.exr"), &sb) == 0 && S_ISREG(sb.st_mode));
    CHECK(file_is(tpath("link.exr"), "via-link"));
    CHECK(file_is(tpath("target.txt"), "T"));
    /* a dangling symlink is replaced too */
    CHECK(symlink("nowhere/x", tpath("dangling.exr")) == 0);
    CHECK(elm_atomic_open(tpath("dangling.exr"), &a, &fd, &err) == ELM_OK);
    CHECK(write_str(fd, "d"));
    CHECK(elm_atomic_commit(a, &err) == ELM_OK);
    CHECK(lstat(tpath("dangling.exr"), &sb) == 0 && S_ISREG(sb.st_mode));
    unlink(tpath("target.txt"));
    unlink(tpath("link.exr"));
    unlink(tpath("dangling.exr"));
}

static void test_failures(void)
{
    elm_error err = { 0 };
    elm_atomic *a = (elm_atomic *)1;
    int fd = 7, temps = 0;
    /* a directory that does not exist */
    elm_status st = elm_atomic_open(tpath("no/such/dir/out.exr"), &a, &fd, &err);
    CHECK_MSG(st == ELM_ERR_IO && a == NULL && fd == -1, "missing dir: %d", st);
    CHECK_MSG(strstr(err.message, "no/such/dir/out.exr") && strstr(err.message, "No such file or directory"),
              "message: %s", err.message);
    /* a regular file used as a directory */
    put_file(tpath("plain.txt"), "x");
    st = elm_atomic_open(tpath("plain.txt/out.exr"), &a, &fd, &err);
    CHECK_MSG(st == ELM_ERR_IO && strstr(err.message, "Not a directory"), "file as dir: %d %s", st, err.message);
    unlink(tpath("plain.txt"));
    /* the target is a directory; a path ending in '/'; "-"; "" */
    CHECK(mkdir(tpath("adir"), 0755) == 0);
    st = elm_atomic_open(tpath("adir"), &a, &fd, &err);
    CHECK_MSG(st == ELM_ERR_INVALID_ARGUMENT && strstr(err.message, "is a directory"), "%s", err.message);
    CHECK(elm_atomic_open(tpath("adir/"), &a, &fd, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_atomic_open("-", &a, &fd, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_atomic_open("", &a, &fd, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(elm_atomic_open(NULL, &a, &fd, &err) == ELM_ERR_INVALID_ARGUMENT);
    rmdir(tpath("adir"));
    /* a very long final name still gets a temp name that fits */
    char longname[300];
    memset(longname, 'n', 250);
    strcpy(longname + 250, ".exr");
    st = elm_atomic_open(tpath(longname), &a, &fd, &err);
    CHECK_MSG(st == ELM_OK, "long name: %s", err.message);
    if (st == ELM_OK) {
        CHECK(write_str(fd, "L"));
        CHECK(elm_atomic_commit(a, &err) == ELM_OK);
        CHECK(file_is(tpath(longname), "L"));
        unlink(tpath(longname));
    }
    /* commit fails when the rename cannot happen (target dir replaced by a
     * non-empty directory at the final path): the temp is removed */
    st = elm_atomic_open(tpath("busy"), &a, &fd, &err);
    CHECK(st == ELM_OK);
    CHECK(mkdir(tpath("busy"), 0755) == 0);
    put_file(tpath("busy/inner"), "i");
    st = elm_atomic_commit(a, &err);
    CHECK_MSG(st == ELM_ERR_IO && strstr(err.message, "busy"), "rename failure: %d %s", st, err.message);
    CHECK(count_entries(tmpdir, &temps) == 1 && temps == 0);
    unlink(tpath("busy/inner"));
    rmdir(tpath("busy"));
    CHECK(elm_atomic_commit(NULL, &err) == ELM_ERR_INVALID_ARGUMENT);
}

static void test_table(void)
{
    elm_error err = { 0 };
    enum { N = 200 };
    elm_atomic *a[N];
    int fd[N], opened = 0, temps = 0;
    elm_status last = ELM_OK;
    for (int i = 0; i < N; i++) {
        char name[32];
        snprintf(name, sizeof name, "many%03d.exr", i);
        last = elm_atomic_open(tpath(name), &a[i], &fd[i], &err);
        if (last != ELM_OK)
            break;
        opened++;
    }
    /* the table grows: no fixed limit (this was 64) */
    CHECK_MSG(opened == N && last == ELM_OK, "opened %d, last %d: %s", opened, last, err.message);
    CHECK(count_entries(tmpdir, &temps) == opened * named && temps == opened * named);
    /* cleanup_all unlinks every registered temp */
    elm_atomic_cleanup_all();
    CHECK(count_entries(tmpdir, &temps) == 0);
    /* the handles stay valid for abort, which then finds nothing to remove */
    for (int i = 0; i < opened; i++)
        elm_atomic_abort(a[i]);
    /* and the slots are free again */
    CHECK(elm_atomic_open(tpath("again.exr"), &a[0], &fd[0], &err) == ELM_OK);
    elm_atomic_abort(a[0]);
    CHECK(count_entries(tmpdir, NULL) == 0);
    /* 100 outputs committed together, all appear */
    for (int i = 0; i < 100; i++) {
        char name[32];
        snprintf(name, sizeof name, "all%03d.exr", i);
        CHECK(elm_atomic_open(tpath(name), &a[i], &fd[i], &err) == ELM_OK);
        CHECK(write_str(fd[i], name));
    }
    CHECK_MSG(elm_atomic_commit_all(a, 100, &err) == ELM_OK, "%s", err.message);
    CHECK(count_entries(tmpdir, &temps) == 100 && temps == 0);
    CHECK(file_is(tpath("all042.exr"), "all042.exr"));
    for (int i = 0; i < 100; i++) {
        char name[32];
        snprintf(name, sizeof name, "all%03d.exr", i);
        unlink(tpath(name));
    }
}

static void on_term(int sig)
{
    elm_atomic_cleanup_all();
    signal(sig, SIG_DFL);
    raise(sig);
}

static void test_signal(void)
{
    /* A child killed mid-write leaves no temp behind. */
    int ready[2];
    CHECK(pipe(ready) == 0);
    pid_t pid = fork();
    if (pid == 0) {
        close(ready[0]);
        signal(SIGTERM, on_term);
        elm_error err = { 0 };
        elm_atomic *a, *b;
        int fa, fb;
        if (elm_atomic_open(tpath("sig1.exr"), &a, &fa, &err) != ELM_OK ||
            elm_atomic_open(tpath("sig2.exr"), &b, &fb, &err) != ELM_OK)
            _exit(3);
        if (write(fa, "partial", 7) != 7 || write(ready[1], "r", 1) != 1)
            _exit(4);
        for (;;)
            pause();
    }
    close(ready[1]);
    char c;
    CHECK(read(ready[0], &c, 1) == 1);
    close(ready[0]);
    int temps = -1;
    CHECK(count_entries(tmpdir, &temps) == 2 * named && temps == 2 * named);
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM);
    CHECK_MSG(count_entries(tmpdir, &temps) == 0, "temps left after SIGTERM: %d", temps);
}

/* Several outputs commit together: a failure before the renames changes
 * no target; device and FIFO targets are refused, never replaced. */
static void test_commit_all(void)
{
    elm_error err = { 0 };
    elm_atomic *a[3];
    int fd[3];
    put_file(tpath("one.exr"), "old1");
    put_file(tpath("two.exr"), "old2");
    CHECK(elm_atomic_open(tpath("one.exr"), &a[0], &fd[0], &err) == ELM_OK);
    CHECK(elm_atomic_open(tpath("two.exr"), &a[1], &fd[1], &err) == ELM_OK);
    CHECK(elm_atomic_open(tpath("three.exr"), &a[2], &fd[2], &err) == ELM_OK);
    CHECK(write_str(fd[0], "new1") && write_str(fd[1], "new2"));
    /* the third file's descriptor goes bad: its fsync fails */
    close(fd[2]);
    CHECK(elm_atomic_commit_all(a, 3, &err) == ELM_ERR_IO && strstr(err.message, "three.exr"));
    CHECK(a[0] == NULL && a[1] == NULL && a[2] == NULL);
    CHECK_MSG(file_is(tpath("one.exr"), "old1") && file_is(tpath("two.exr"), "old2"), "targets replaced");
    int temps = -1;
    CHECK_MSG(count_entries(tmpdir, &temps) == 2 && temps == 0, "left: %d temps", temps);
    unlink(tpath("one.exr"));
    unlink(tpath("two.exr"));
    /* a FIFO and a device are not regular files: refused, left alone */
    CHECK(mkfifo(tpath("fifo.exr"), 0644) == 0);
    elm_atomic *f = NULL;
    int ffd;
    CHECK_MSG(elm_atomic_open(tpath("fifo.exr"), &f, &ffd, &err) == ELM_ERR_INVALID_ARGUMENT &&
              strstr(err.message, "FIFO") && !f, "%s", err.message);
    struct stat sb;
    CHECK(lstat(tpath("fifo.exr"), &sb) == 0 && S_ISFIFO(sb.st_mode));
    unlink(tpath("fifo.exr"));
    CHECK(symlink("/dev/null", tpath("null.exr")) == 0);
    CHECK(elm_atomic_open(tpath("null.exr"), &f, &ffd, &err) == ELM_ERR_INVALID_ARGUMENT);
    CHECK(lstat("/dev/null", &sb) == 0 && S_ISCHR(sb.st_mode));
    unlink(tpath("null.exr"));
    CHECK(count_entries(tmpdir, NULL) == 0);
}

int main(void)
{
    (void)check_scenes_dir;     /* check.h's helper; this test needs no scenes */
    snprintf(tmpdir, sizeof tmpdir, "%s/elm-test-atomic-XXXXXX",
             getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    /* the named temps (the fallback), then O_TMPFILE where /tmp has it */
    for (named = 1; named >= 0; named--) {
        elm_atomic_use_tmpfile(!named);
        if (!named) {
            elm_atomic *probe = NULL;
            int fd = -1;
            elm_error err = { 0 };
            if (elm_atomic_open(tpath("probe"), &probe, &fd, &err) == ELM_OK &&
                !elm_atomic_is_anonymous(probe)) {
                printf("SKIPPED: no O_TMPFILE in %s: only the named temps were tested\n", tmpdir);
                elm_atomic_abort(probe);
                break;
            }
            elm_atomic_abort(probe);
        }
        test_basic();
        test_symlink();
        test_failures();
        test_table();
        test_signal();
        test_commit_all();
    }
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", tmpdir);
    return check_summary("test_atomic");
}
