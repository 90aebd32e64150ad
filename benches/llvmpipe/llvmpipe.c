/*
 * Mesa llvmpipe's time for the frame `phongref raster` draws: an OBJ mesh
 * framed as docs/bvh-bench.md's workloads (and benches/scenes/framed.py)
 * frame it, 1024 x 1024 by default, a point and a directional light, one
 * glossy material, two-sided lighting, depth test, no culling. Drawn off
 * screen through OSMesa (Debian: libosmesa6-dev), which renders with
 * llvmpipe; its threads come from LP_NUM_THREADS.
 *
 *   flat     fixed-function lighting, GL_FLAT, face normals
 *   gouraud  fixed-function lighting, GL_SMOOTH, area-weighted vertex normals
 *   phong    a per-fragment GLSL Blinn-Phong shader of the same two lights
 *
 * Lighting is OpenGL's with GL_LIGHT_MODEL_LOCAL_VIEWER (the contract's
 * Blinn-Phong: docs/scene-format.md). A frame is glClear + the draw +
 * glFinish, as `phongref raster` times the vertex transform to the last
 * shaded pixel; the vertex data sits in buffer objects, uploaded once.
 * Prints one JSON line: the median of --frames frames after --warmup.
 *
 *   llvmpipe MESH.obj MODE [--size N] [--frames N] [--warmup N] [--float] [--ppm OUT.ppm]
 *
 * (--ppm writes the last frame, bottom row first as GL reads, for a look.)
 *
 * Build: cc -O2 -o out/bin/llvmpipe benches/llvmpipe/llvmpipe.c -lOSMesa -lm
 * (benches/llvmpipe/compare.py builds and runs it).
 */
#define GL_GLEXT_PROTOTYPES
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct { float x, y, z; } V3;

static V3 v3(float x, float y, float z) { V3 v = {x, y, z}; return v; }
static V3 add(V3 a, V3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static V3 sub(V3 a, V3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static V3 mul(V3 a, float s) { return v3(a.x * s, a.y * s, a.z * s); }
static float dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static V3 cross(V3 a, V3 b) {
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static V3 normalize(V3 a) {
    float l = sqrtf(dot(a, a));
    return l > 0 ? mul(a, 1.0f / l) : a;
}

static void die(const char *what) {
    fprintf(stderr, "llvmpipe: %s\n", what);
    exit(2);
}

/* The mesh: positions and triangles (polygons fan-triangulated). */
typedef struct {
    V3 *p;
    size_t np, cp;
    unsigned *tri;
    size_t nt, ct;
} Mesh;

static void push_v(Mesh *m, V3 v) {
    if (m->np == m->cp) {
        m->cp = m->cp ? 2 * m->cp : 1024;
        m->p = realloc(m->p, m->cp * sizeof *m->p);
    }
    m->p[m->np++] = v;
}

static void push_t(Mesh *m, unsigned a, unsigned b, unsigned c) {
    if (m->nt + 3 > m->ct) {
        m->ct = m->ct ? 2 * m->ct : 3072;
        m->tri = realloc(m->tri, m->ct * sizeof *m->tri);
    }
    m->tri[m->nt++] = a;
    m->tri[m->nt++] = b;
    m->tri[m->nt++] = c;
}

static Mesh load_obj(const char *path) {
    Mesh m = {0};
    FILE *f = fopen(path, "r");
    if (!f) die("cannot open the mesh");
    char line[4096];
    while (fgets(line, sizeof line, f)) {
        if (line[0] == 'v' && line[1] == ' ') {
            V3 v;
            if (sscanf(line + 2, "%f %f %f", &v.x, &v.y, &v.z) == 3) push_v(&m, v);
        } else if (line[0] == 'f' && line[1] == ' ') {
            long idx[64];
            int n = 0;
            for (char *t = strtok(line + 2, " \t\r\n"); t && n < 64; t = strtok(NULL, " \t\r\n")) {
                long k = strtol(t, NULL, 10);
                idx[n++] = k < 0 ? (long)m.np + k : k - 1;
            }
            for (int i = 1; i + 1 < n; i++) push_t(&m, idx[0], idx[i], idx[i + 1]);
        }
    }
    fclose(f);
    if (m.nt == 0) die("the mesh has no faces");
    return m;
}

/* Column-major 4x4 matrices, as OpenGL takes them. */
typedef struct { float m[16]; } M4;

static M4 look_at(V3 eye, V3 at, V3 up) {
    V3 f = normalize(sub(at, eye));
    V3 s = normalize(cross(f, up));
    V3 u = cross(s, f);
    M4 r = {{s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0,
             -dot(s, eye), -dot(u, eye), dot(f, eye), 1}};
    return r;
}

static V3 apply(const M4 *a, V3 p, float w, float *wout) {
    const float *m = a->m;
    V3 r = v3(m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12] * w,
              m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13] * w,
              m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14] * w);
    *wout = w;
    return r;
}

static const char *VERTEX =
    "#version 120\n"
    "varying vec3 p;\n"
    "varying vec3 n;\n"
    "void main() {\n"
    "  p = (gl_ModelViewMatrix * gl_Vertex).xyz;\n"
    "  n = gl_NormalMatrix * gl_Normal;\n"
    "  gl_Position = ftransform();\n"
    "}\n";

/* Blinn-Phong per fragment, local viewer, two-sided: the fixed-function
 * equation of the other modes, evaluated at each pixel. */
static const char *FRAGMENT =
    "#version 120\n"
    "varying vec3 p;\n"
    "varying vec3 n;\n"
    "uniform vec4 lpos[2];\n"
    "uniform vec3 lcol[2];\n"
    "uniform vec3 ambient, ka, kd, ks;\n"
    "uniform float shininess;\n"
    "void main() {\n"
    "  vec3 N = normalize(gl_FrontFacing ? n : -n);\n"
    "  vec3 V = normalize(-p);\n"
    "  vec3 c = ka * ambient;\n"
    "  for (int i = 0; i < 2; i++) {\n"
    "    vec3 L = normalize(lpos[i].w == 0.0 ? lpos[i].xyz : lpos[i].xyz - p);\n"
    "    float d = dot(N, L);\n"
    "    if (d > 0.0) {\n"
    "      float s = pow(max(dot(N, normalize(L + V)), 0.0), shininess);\n"
    "      c += lcol[i] * (kd * d + ks * s);\n"
    "    }\n"
    "  }\n"
    "  gl_FragColor = vec4(c, 1.0);\n"
    "}\n";

static GLuint shader(GLenum kind, const char *src) {
    GLuint s = glCreateShader(kind);
    glShaderSource(s, 1, &src, NULL);
    glCompileShader(s);
    GLint ok;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[2048];
        glGetShaderInfoLog(s, sizeof log, NULL, log);
        fprintf(stderr, "%s\n", log);
        die("shader does not compile");
    }
    return s;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double now_ms(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

int main(int argc, char **argv) {
    if (argc < 3) die("usage: llvmpipe MESH.obj flat|gouraud|phong [--size N] [--frames N] [--warmup N] [--float]");
    const char *path = argv[1], *mode = argv[2];
    int size = 1024, frames = 21, warmup = 3, fl = 0;
    const char *ppm = NULL;
    for (int i = 3; i < argc; i++) {
        if (!strcmp(argv[i], "--size") && i + 1 < argc) size = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--frames") && i + 1 < argc) frames = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--warmup") && i + 1 < argc) warmup = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--float")) fl = 1;
        else if (!strcmp(argv[i], "--ppm") && i + 1 < argc) ppm = argv[++i];
        else die("unknown option");
    }
    int flat = !strcmp(mode, "flat"), phong = !strcmp(mode, "phong");
    if (!flat && !phong && strcmp(mode, "gouraud")) die("mode: flat, gouraud or phong");
    if (size < 1 || frames < 1 || warmup < 0) die("bad --size, --frames or --warmup");

    Mesh m = load_obj(path);
    size_t ntri = m.nt / 3;
    /* The frame of docs/bvh-bench.md: box, centre, half diagonal. */
    V3 lo = v3(INFINITY, INFINITY, INFINITY), hi = v3(-INFINITY, -INFINITY, -INFINITY);
    for (size_t i = 0; i < m.nt; i++) {
        if (m.tri[i] >= m.np) die("a face index is out of range");
        V3 p = m.p[m.tri[i]];
        lo = v3(fminf(lo.x, p.x), fminf(lo.y, p.y), fminf(lo.z, p.z));
        hi = v3(fmaxf(hi.x, p.x), fmaxf(hi.y, p.y), fmaxf(hi.z, p.z));
    }
    V3 c = mul(add(lo, hi), 0.5f);
    float r = 0.5f * sqrtf(dot(sub(hi, lo), sub(hi, lo)));
    V3 eye = add(c, mul(v3(0, 0.3f, 2.5f), r));
    V3 light = add(c, mul(v3(1.5f, 2.5f, 1.5f), r));

    /* Vertex data: shared vertices with area-weighted normals, or for flat
     * shading three vertices per triangle with its face normal. */
    size_t nv = flat ? m.nt : m.np;
    float *vn = calloc(nv * 6, sizeof(float));
    for (size_t t = 0; t < ntri; t++) {
        unsigned *k = &m.tri[3 * t];
        V3 a = m.p[k[0]], b = m.p[k[1]], d = m.p[k[2]];
        V3 n = cross(sub(b, a), sub(d, a)); /* twice the area, as a weight */
        for (int j = 0; j < 3; j++) {
            size_t v = flat ? 3 * t + j : k[j];
            V3 p = m.p[k[j]];
            float *o = &vn[6 * v];
            o[0] = p.x, o[1] = p.y, o[2] = p.z;
            if (flat) n = normalize(n);
            o[3] += n.x, o[4] += n.y, o[5] += n.z;
        }
    }

    OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, NULL);
    if (!ctx) die("OSMesaCreateContextExt failed");
    void *buf = malloc((size_t)size * size * 4 * (fl ? sizeof(float) : 1));
    if (!OSMesaMakeCurrent(ctx, buf, fl ? GL_FLOAT : GL_UNSIGNED_BYTE, size, size))
        die("OSMesaMakeCurrent failed");

    GLuint vbo, ibo;
    glGenBuffers(1, &vbo);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, nv * 6 * sizeof(float), vn, GL_STATIC_DRAW);
    glVertexPointer(3, GL_FLOAT, 6 * sizeof(float), (void *)0);
    glNormalPointer(GL_FLOAT, 6 * sizeof(float), (void *)(3 * sizeof(float)));
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_NORMAL_ARRAY);
    if (!flat) {
        glGenBuffers(1, &ibo);
        glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo);
        glBufferData(GL_ELEMENT_ARRAY_BUFFER, m.nt * sizeof(unsigned), m.tri, GL_STATIC_DRAW);
    }

    glViewport(0, 0, size, size);
    glEnable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);
    glClearColor(0, 0, 0, 0);
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    float near = 0.05f * r, far = 10.0f * r, top = near * tanf(22.5f * (float)M_PI / 180);
    glFrustum(-top, top, -top, top, near, far);
    glMatrixMode(GL_MODELVIEW);
    M4 view = look_at(eye, c, v3(0, 1, 0));
    glLoadMatrixf(view.m);
    glEnable(GL_NORMALIZE); /* area-weighted normals are not unit */

    float pos0[4] = {light.x, light.y, light.z, 1}, pos1[4] = {0.3f, 1.0f, 0.5f, 0};
    float col0[4] = {0.8f, 0.8f, 0.8f, 1}, col1[4] = {0.4f, 0.4f, 0.4f, 1};
    float ambient[4] = {0.1f, 0.1f, 0.1f, 1}, black[4] = {0, 0, 0, 1};
    float ka[4] = {0.2f, 0.2f, 0.2f, 1}, kd[4] = {0.7f, 0.6f, 0.5f, 1}, ks[4] = {0.5f, 0.5f, 0.5f, 1};
    GLuint prog = 0;
    if (phong) {
        prog = glCreateProgram();
        glAttachShader(prog, shader(GL_VERTEX_SHADER, VERTEX));
        glAttachShader(prog, shader(GL_FRAGMENT_SHADER, FRAGMENT));
        glLinkProgram(prog);
        GLint ok;
        glGetProgramiv(prog, GL_LINK_STATUS, &ok);
        if (!ok) die("program does not link");
        glUseProgram(prog);
        /* Light positions in eye space, as glLightfv would store them. */
        float w;
        V3 e0 = apply(&view, light, 1, &w), e1 = apply(&view, v3(0.3f, 1.0f, 0.5f), 0, &w);
        float lpos[8] = {e0.x, e0.y, e0.z, 1, e1.x, e1.y, e1.z, 0};
        float lcol[6] = {0.8f, 0.8f, 0.8f, 0.4f, 0.4f, 0.4f};
        glUniform4fv(glGetUniformLocation(prog, "lpos"), 2, lpos);
        glUniform3fv(glGetUniformLocation(prog, "lcol"), 2, lcol);
        glUniform3fv(glGetUniformLocation(prog, "ambient"), 1, ambient);
        glUniform3fv(glGetUniformLocation(prog, "ka"), 1, ka);
        glUniform3fv(glGetUniformLocation(prog, "kd"), 1, kd);
        glUniform3fv(glGetUniformLocation(prog, "ks"), 1, ks);
        glUniform1f(glGetUniformLocation(prog, "shininess"), 30.0f);
    } else {
        glEnable(GL_LIGHTING);
        glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, GL_TRUE);
        glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
        glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
        GLenum lights[2] = {GL_LIGHT0, GL_LIGHT1};
        float *pos[2] = {pos0, pos1}, *col[2] = {col0, col1};
        for (int i = 0; i < 2; i++) {
            glEnable(lights[i]);
            glLightfv(lights[i], GL_POSITION, pos[i]); /* through the view matrix */
            glLightfv(lights[i], GL_AMBIENT, black);
            glLightfv(lights[i], GL_DIFFUSE, col[i]);
            glLightfv(lights[i], GL_SPECULAR, col[i]);
        }
        glMaterialfv(GL_FRONT_AND_BACK, GL_AMBIENT, ka);
        glMaterialfv(GL_FRONT_AND_BACK, GL_DIFFUSE, kd);
        glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, ks);
        glMaterialf(GL_FRONT_AND_BACK, GL_SHININESS, 30.0f);
        glShadeModel(flat ? GL_FLAT : GL_SMOOTH);
    }

    double *ms = malloc(frames * sizeof(double));
    for (int f = -warmup; f < frames; f++) {
        double t0 = now_ms();
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        if (flat) glDrawArrays(GL_TRIANGLES, 0, (GLsizei)m.nt);
        else glDrawElements(GL_TRIANGLES, (GLsizei)m.nt, GL_UNSIGNED_INT, (void *)0);
        glFinish();
        if (f >= 0) ms[f] = now_ms() - t0;
    }
    if (glGetError() != GL_NO_ERROR) die("a GL error");
    qsort(ms, frames, sizeof *ms, cmp);
    /* A covered pixel, so that a broken setup does not pass for fast. */
    size_t covered = 0;
    for (size_t i = 0; i < (size_t)size * size; i++) {
        int on = fl ? ((float *)buf)[4 * i] + ((float *)buf)[4 * i + 1] > 0
                    : ((unsigned char *)buf)[4 * i] + ((unsigned char *)buf)[4 * i + 1] > 0;
        covered += on;
    }
    if (ppm) {
        FILE *o = fopen(ppm, "wb");
        if (!o) die("cannot write the PPM");
        fprintf(o, "P6 %d %d 255\n", size, size);
        for (int y = size - 1; y >= 0; y--)
            for (int x = 0; x < size; x++)
                for (int k = 0; k < 3; k++) {
                    size_t i = 4 * ((size_t)y * size + x) + k;
                    float v = fl ? ((float *)buf)[i] * 255.0f + 0.5f : ((unsigned char *)buf)[i];
                    fputc(v > 255 ? 255 : (int)v, o);
                }
        fclose(o);
    }
    const char *threads = getenv("LP_NUM_THREADS");
    printf("{\"renderer\": \"%s\", \"mesh\": \"%s\", \"mode\": \"%s\", \"triangles\": %zu, "
           "\"size\": %d, \"float\": %s, \"lp_num_threads\": \"%s\", \"frames\": %d, "
           "\"median_ms\": %.3f, \"min_ms\": %.3f, \"lit_pixels\": %zu}\n",
           (const char *)glGetString(GL_RENDERER), path, mode, ntri, size, fl ? "true" : "false",
           threads ? threads : "", frames, ms[frames / 2], ms[0], covered);
    OSMesaDestroyContext(ctx);
    return 0;
}
