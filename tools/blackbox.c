/* SPDX-License-Identifier: Apache-2.0 */
/*
 * divebuddy-blackbox: read a black box file (db_blackbox.h), even a torn or damaged one, and turn
 * it into CSV (snapshots; events in a second file), a PNG plot, or a summary.  docs/blackbox.md.
 */
#include <cairo.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "db_blackbox.h"

static const char *const leg_names[DB_LEGS] = {"FL", "ML", "HL", "FR", "MR", "HR"};
static const char *const effort_names[DB_BB_EFFORTS] = {"surge", "heave", "pitch", "roll", "yaw"};

/*
 * fontconfig (under cairo's text) keeps its configuration until FcFini(), which this program does
 * not link; tell LeakSanitizer (SAN=1 builds) that those blocks are not ours.  Unused otherwise.
 */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) { return "leak:libfontconfig.so\n"; }

static int usage(FILE *f, int rc)
{
	fprintf(f, "usage: divebuddy-blackbox FILE [--csv OUT.csv] [--events OUT.csv] [--png OUT.png] [--summary]\n"
		   "Read a divebuddy black box file (also a torn or damaged one) and convert what is readable.\n"
		   "\n"
		   "  -c, --csv OUT.csv     snapshots, one row each, with a header; the events go to\n"
		   "                        OUT-events.csv unless --events names another file\n"
		   "  -e, --events OUT.csv  events (MODE, COMMAND, FAILSAFE, FAULT, TEXT, LOST), one row each\n"
		   "  -p, --png OUT.png     plot: depth and target, attitude, efforts against time, with\n"
		   "                        markers for mode changes, failsafes and faults\n"
		   "  -s, --summary         counts per kind, time span, bytes skipped, CRC failures\n"
		   "                        (the default when no output is asked for)\n"
		   "  -h, --help            this text\n"
		   "\n"
		   "Exit status: 0 converted (damage is reported on stderr as a warning), 1 nothing readable\n"
		   "(no valid header and no valid record) or an output could not be written, 2 usage.\n");
	return rc;
}

struct input {
	const uint8_t *buf;
	size_t len;
	void *map;
};

static int input_open(struct input *in, const char *path)
{
	memset(in, 0, sizeof *in);
	int fd = open(path, O_RDONLY | O_CLOEXEC);
	struct stat st;
	if (fd < 0 || fstat(fd, &st)) {
		int e = errno;
		if (fd >= 0)
			close(fd);
		return -e;
	}
	if (!S_ISREG(st.st_mode)) {
		close(fd);
		return -EINVAL;
	}
	if (st.st_size > 0) {
		in->map = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_PRIVATE, fd, 0);
		if (in->map == MAP_FAILED) {
			int e = errno;
			close(fd);
			return -e;
		}
		in->buf = in->map;
		in->len = (size_t)st.st_size;
	}
	close(fd);
	return 0;
}

/* ---- CSV -------------------------------------------------------------------------------------- */

static void csv_text(FILE *f, const char *s)
{
	fputc('"', f);
	for (; *s; s++) {
		if (*s == '"')
			fputc('"', f);
		fputc(*s, f);
	}
	fputc('"', f);
}

static void csv_snapshot_header(FILE *f)
{
	fprintf(f, "t_us,t_s,mode,failsafe_bits,depth_m,depth_target_m,roll_rad,pitch_rad,yaw_rad");
	for (int i = 0; i < DB_BB_EFFORTS; i++)
		fprintf(f, ",effort_%s", effort_names[i]);
	static const char *const groups[4] = {"angle_rad", "target_rad", "current_a", "temp_c"};
	for (int g = 0; g < 4; g++)
		for (int i = 0; i < DB_LEGS; i++)
			fprintf(f, ",leg_%s_%s", leg_names[i], groups[g]);
	fprintf(f, ",battery_v,loop_max_ns,loop_overruns\n");
}

static void csv_snapshot(FILE *f, const struct db_bb_record *r, uint64_t t0)
{
	const struct db_bb_snapshot *s = &r->u.snapshot;
	fprintf(f, "%" PRIu64 ",%.6f,%" PRIu32 ",%" PRIu32 ",%.9g,%.9g,%.9g,%.9g,%.9g", r->t_us,
		((double)r->t_us - (double)t0) * 1e-6, s->mode, s->failsafe_bits, s->depth_m, s->depth_target_m,
		s->roll_rad, s->pitch_rad, s->yaw_rad);
	for (int i = 0; i < DB_BB_EFFORTS; i++)
		fprintf(f, ",%.9g", s->effort[i]);
	const float *groups[4] = {s->leg_angle_rad, s->leg_target_rad, s->leg_current_a, s->leg_temp_c};
	for (int g = 0; g < 4; g++)
		for (int i = 0; i < DB_LEGS; i++)
			fprintf(f, ",%.9g", groups[g][i]);
	fprintf(f, ",%.9g,%" PRIu32 ",%" PRIu32 "\n", s->battery_v, s->loop_max_ns, s->loop_overruns);
}

static void csv_event_header(FILE *f)
{
	fprintf(f, "t_us,t_s,kind,from_mode,to_mode,msgid,sysid,compid,command,result,failsafe_id,action,active,"
		   "severity,dropped,text\n");
}

static void csv_event(FILE *f, const struct db_bb_record *r, uint64_t t0)
{
	fprintf(f, "%" PRIu64 ",%.6f,%s,", r->t_us, ((double)r->t_us - (double)t0) * 1e-6, db_bb_kind_name(r->kind));
	switch (r->kind) {
	case DB_BB_KIND_MODE:
		fprintf(f, "%u,%u,,,,,,,,,,,", r->u.mode.from, r->u.mode.to);
		break;
	case DB_BB_KIND_COMMAND:
		fprintf(f, ",,%" PRIu32 ",%u,%u,%u,", r->u.command.msgid, r->u.command.sysid, r->u.command.compid,
			r->u.command.command);
		if (r->u.command.result != DB_BB_RESULT_NONE)
			fprintf(f, "%u", r->u.command.result);
		fprintf(f, ",,,,,,");
		break;
	case DB_BB_KIND_FAILSAFE:
		fprintf(f, ",,,,,,,%u,%u,%u,,,", r->u.failsafe.id, r->u.failsafe.action, r->u.failsafe.active);
		break;
	case DB_BB_KIND_FAULT:
	case DB_BB_KIND_TEXT:
		fprintf(f, ",,,,,,,,,,%u,,", r->u.text.severity);
		break;
	case DB_BB_KIND_LOST:
		fprintf(f, ",,,,,,,,,,,%" PRIu64 ",", r->u.lost.dropped);
		break;
	default:
		fprintf(f, ",,,,,,,,,,,,");
	}
	csv_text(f, r->text);
	fputc('\n', f);
}

/* ---- plot ------------------------------------------------------------------------------------- */

#define PLOT_W 1200
#define PLOT_H 1000
#define PLOT_LEFT 80
#define PLOT_RIGHT 150 /* legend */
#define PLOT_TOP 190   /* event labels */
#define PLOT_BOTTOM 50
#define PLOT_GAP 30
#define PLOT_COLS (PLOT_W - PLOT_LEFT - PLOT_RIGHT)
#define PANELS 3
#define SERIES 10 /* depth, target, roll, pitch, yaw, 5 efforts */

static const int series_panel[SERIES] = {0, 0, 1, 1, 1, 2, 2, 2, 2, 2};
static const char *const series_name[SERIES] = {"depth", "target", "roll", "pitch", "yaw",
						"surge", "heave", "pitch", "roll", "yaw"};
static const double series_rgb[SERIES][3] = {
	{0.0, 0.3, 0.8}, {0.9, 0.5, 0.0}, {0.8, 0.1, 0.1}, {0.1, 0.6, 0.1}, {0.2, 0.2, 0.9},
	{0.0, 0.0, 0.0}, {0.0, 0.5, 0.9}, {0.1, 0.6, 0.1}, {0.8, 0.1, 0.1}, {0.6, 0.2, 0.7},
};
static const char *const panel_title[PANELS] = {"depth (m, down)", "attitude (deg)", "efforts (-1..1)"};

struct column {
	float lo[SERIES], hi[SERIES];
	unsigned has; /* bit per series */
};

struct marker {
	double t_s;
	uint8_t kind;
	char label[48];
};

struct plot {
	double t0_us, span_s;
	struct column col[PLOT_COLS];
	double lo[PANELS], hi[PANELS];
	bool any[PANELS];
	struct marker *mark;
	size_t nmark, capmark;
};

static int plot_x_col(const struct plot *p, double t_s)
{
	int c = (int)floor(t_s / p->span_s * (PLOT_COLS - 1) + 0.5);
	return c < 0 ? 0 : c >= PLOT_COLS ? PLOT_COLS - 1 : c;
}

static void plot_add(struct plot *p, const struct db_bb_record *r)
{
	const double t_s = ((double)r->t_us - p->t0_us) * 1e-6;
	if (r->kind == DB_BB_KIND_SNAPSHOT) {
		const struct db_bb_snapshot *s = &r->u.snapshot;
		float v[SERIES] = {s->depth_m, s->depth_target_m, (float)(s->roll_rad * 180 / M_PI),
				   (float)(s->pitch_rad * 180 / M_PI), (float)(s->yaw_rad * 180 / M_PI)};
		for (int i = 0; i < DB_BB_EFFORTS; i++)
			v[5 + i] = s->effort[i];
		struct column *c = &p->col[plot_x_col(p, t_s)];
		for (int i = 0; i < SERIES; i++) {
			if (!isfinite(v[i]) || fabsf(v[i]) > 1e6f)
				continue;
			if (!(c->has & 1u << i) || v[i] < c->lo[i])
				c->lo[i] = v[i];
			if (!(c->has & 1u << i) || v[i] > c->hi[i])
				c->hi[i] = v[i];
			c->has |= 1u << i;
			const int k = series_panel[i];
			if (!p->any[k] || v[i] < p->lo[k])
				p->lo[k] = v[i];
			if (!p->any[k] || v[i] > p->hi[k])
				p->hi[k] = v[i];
			p->any[k] = true;
		}
		return;
	}
	if (r->kind != DB_BB_KIND_MODE && r->kind != DB_BB_KIND_FAILSAFE && r->kind != DB_BB_KIND_FAULT &&
	    r->kind != DB_BB_KIND_LOST)
		return;
	if (p->nmark == p->capmark) {
		size_t cap = p->capmark ? 2 * p->capmark : 64;
		struct marker *m = realloc(p->mark, cap * sizeof *m);
		if (!m)
			return; /* a marker less in the picture */
		p->mark = m;
		p->capmark = cap;
	}
	struct marker *m = &p->mark[p->nmark++];
	m->t_s = t_s;
	m->kind = r->kind;
	if (r->kind == DB_BB_KIND_MODE)
		snprintf(m->label, sizeof m->label, "mode %u>%u %.26s", r->u.mode.from, r->u.mode.to, r->text);
	else if (r->kind == DB_BB_KIND_FAILSAFE)
		snprintf(m->label, sizeof m->label, "FS%u %s %.26s", r->u.failsafe.id, r->u.failsafe.active ? "on" : "off",
			 r->text);
	else if (r->kind == DB_BB_KIND_LOST)
		snprintf(m->label, sizeof m->label, "lost %" PRIu64, r->u.lost.dropped);
	else
		snprintf(m->label, sizeof m->label, "fault %.30s", r->text);
}

static double nice_step(double range)
{
	double raw = range / 5, mag = pow(10, floor(log10(raw))), n = raw / mag;
	return (n < 1.5 ? 1 : n < 3.5 ? 2 : n < 7.5 ? 5 : 10) * mag;
}

static void marker_rgb(cairo_t *cr, uint8_t kind)
{
	if (kind == DB_BB_KIND_MODE)
		cairo_set_source_rgb(cr, 0.1, 0.3, 0.9);
	else if (kind == DB_BB_KIND_FAILSAFE)
		cairo_set_source_rgb(cr, 0.9, 0.0, 0.0);
	else if (kind == DB_BB_KIND_FAULT)
		cairo_set_source_rgb(cr, 0.9, 0.5, 0.0);
	else
		cairo_set_source_rgb(cr, 0.8, 0.0, 0.8);
}

static int plot_write(struct plot *p, const char *path, const char *title)
{
	cairo_surface_t *sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, PLOT_W, PLOT_H);
	cairo_t *cr = cairo_create(sf);
	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
	cairo_set_font_size(cr, 12);
	cairo_set_source_rgb(cr, 0, 0, 0);
	cairo_move_to(cr, PLOT_LEFT, 20);
	cairo_show_text(cr, title);

	const double ph = (PLOT_H - PLOT_TOP - PLOT_BOTTOM - (PANELS - 1) * PLOT_GAP) / (double)PANELS;
	double top[PANELS];
	for (int k = 0; k < PANELS; k++) {
		top[k] = PLOT_TOP + k * (ph + PLOT_GAP);
		if (k == 2)
			p->lo[k] = fmin(p->lo[k], -1), p->hi[k] = fmax(p->hi[k], 1), p->any[k] = true;
		if (!p->any[k])
			p->lo[k] = 0, p->hi[k] = 1;
		if (p->hi[k] - p->lo[k] < 1e-6)
			p->lo[k] -= 0.5, p->hi[k] += 0.5;
		const double pad = 0.05 * (p->hi[k] - p->lo[k]);
		p->lo[k] -= pad, p->hi[k] += pad;
	}
	/* y of a value in panel k; depth grows downwards, as the robot goes. */
	#define Y(k, v) ((k) == 0 ? top[k] + ((v) - p->lo[k]) / (p->hi[k] - p->lo[k]) * ph \
				  : top[k] + ph - ((v) - p->lo[k]) / (p->hi[k] - p->lo[k]) * ph)
	const double xs = (double)(PLOT_COLS - 1) / p->span_s;

	for (int k = 0; k < PANELS; k++) {
		/* frame, grid, ticks */
		cairo_set_line_width(cr, 1);
		cairo_set_source_rgb(cr, 0, 0, 0);
		cairo_rectangle(cr, PLOT_LEFT, top[k], PLOT_COLS, ph);
		cairo_stroke(cr);
		cairo_move_to(cr, PLOT_LEFT, top[k] - 6);
		cairo_show_text(cr, panel_title[k]);
		const double ys = nice_step(p->hi[k] - p->lo[k]);
		for (double v = ceil(p->lo[k] / ys) * ys; v <= p->hi[k]; v += ys) {
			const double y = Y(k, v);
			cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
			cairo_move_to(cr, PLOT_LEFT, y);
			cairo_line_to(cr, PLOT_LEFT + PLOT_COLS, y);
			cairo_stroke(cr);
			char lab[32];
			snprintf(lab, sizeof lab, "%g", fabs(v) < ys * 1e-6 ? 0.0 : v);
			cairo_set_source_rgb(cr, 0, 0, 0);
			cairo_move_to(cr, 10, y + 4);
			cairo_show_text(cr, lab);
		}
		const double ts = nice_step(p->span_s);
		for (double t = 0; t <= p->span_s; t += ts) {
			const double x = PLOT_LEFT + t * xs;
			cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
			cairo_move_to(cr, x, top[k]);
			cairo_line_to(cr, x, top[k] + ph);
			cairo_stroke(cr);
			if (k == PANELS - 1) {
				char lab[32];
				snprintf(lab, sizeof lab, "%g", t);
				cairo_set_source_rgb(cr, 0, 0, 0);
				cairo_move_to(cr, x - 8, top[k] + ph + 16);
				cairo_show_text(cr, lab);
			}
		}
		if (k == PANELS - 1) {
			cairo_move_to(cr, PLOT_LEFT + PLOT_COLS / 2.0 - 60, top[k] + ph + 36);
			cairo_show_text(cr, "time since first record (s)");
		}
	}
	/* event markers across every panel, labels above the first */
	double last_label_x = -1e9;
	for (size_t i = 0; i < p->nmark; i++) {
		const double x = PLOT_LEFT + fmin(fmax(p->mark[i].t_s, 0), p->span_s) * xs;
		marker_rgb(cr, p->mark[i].kind);
		cairo_set_line_width(cr, 1);
		for (int k = 0; k < PANELS; k++) {
			cairo_move_to(cr, x, top[k]);
			cairo_line_to(cr, x, top[k] + ph);
		}
		cairo_stroke(cr);
		if (x - last_label_x >= 13) {
			cairo_save(cr);
			cairo_move_to(cr, x + 4, PLOT_TOP - 8);
			cairo_rotate(cr, -M_PI / 2);
			cairo_set_font_size(cr, 10);
			char lab[30]; /* what fits in the 160 px above the plots at 10 px */
			const size_t n = strnlen(p->mark[i].label, sizeof lab - 1);
			memcpy(lab, p->mark[i].label, n);
			lab[n] = 0;
			cairo_show_text(cr, lab);
			cairo_restore(cr);
			last_label_x = x;
		}
	}
	/* the series: per pixel column, a stroke from its lowest to its highest value */
	cairo_set_line_width(cr, 1.3);
	for (int i = 0; i < SERIES; i++) {
		const int k = series_panel[i];
		bool started = false;
		for (int c = 0; c < PLOT_COLS; c++) {
			if (!(p->col[c].has & 1u << i))
				continue;
			const double x = PLOT_LEFT + c;
			if (!started)
				cairo_move_to(cr, x, Y(k, p->col[c].lo[i]));
			else
				cairo_line_to(cr, x, Y(k, p->col[c].lo[i]));
			cairo_line_to(cr, x, Y(k, p->col[c].hi[i]));
			started = true;
		}
		cairo_set_source_rgb(cr, series_rgb[i][0], series_rgb[i][1], series_rgb[i][2]);
		if (i == 1)
			cairo_set_dash(cr, (const double[]){6, 4}, 2, 0);
		cairo_stroke(cr);
		cairo_set_dash(cr, NULL, 0, 0);
	}
	/* legends */
	int row[PANELS] = {0};
	for (int i = 0; i < SERIES; i++) {
		const int k = series_panel[i];
		const double y = top[k] + 14 + 16 * row[k]++;
		cairo_set_source_rgb(cr, series_rgb[i][0], series_rgb[i][1], series_rgb[i][2]);
		cairo_rectangle(cr, PLOT_LEFT + PLOT_COLS + 12, y - 8, 14, 3);
		cairo_fill(cr);
		cairo_move_to(cr, PLOT_LEFT + PLOT_COLS + 32, y - 3);
		cairo_show_text(cr, series_name[i]);
	}
	static const uint8_t kinds[4] = {DB_BB_KIND_MODE, DB_BB_KIND_FAILSAFE, DB_BB_KIND_FAULT, DB_BB_KIND_LOST};
	static const char *const knames[4] = {"mode change", "failsafe", "fault", "records lost"};
	for (int i = 0; i < 4; i++) {
		const double y = 40 + 16 * i;
		marker_rgb(cr, kinds[i]);
		cairo_rectangle(cr, PLOT_LEFT + PLOT_COLS + 12, y - 8, 3, 12);
		cairo_fill(cr);
		cairo_move_to(cr, PLOT_LEFT + PLOT_COLS + 22, y + 2);
		cairo_show_text(cr, knames[i]);
	}
	#undef Y
	cairo_destroy(cr);
	cairo_status_t st = cairo_surface_write_to_png(sf, path);
	cairo_surface_destroy(sf);
	if (st != CAIRO_STATUS_SUCCESS) {
		fprintf(stderr, "divebuddy-blackbox: %s: %s\n", path, cairo_status_to_string(st));
		return -EIO;
	}
	return 0;
}

/* ---- main ------------------------------------------------------------------------------------- */

static void summary(FILE *f, const char *path, const struct input *in, const struct db_bb_reader *r)
{
	const struct db_bb_reader_stats *s = &r->stats;
	fprintf(f, "file: %s (%zu bytes)\n", path, in->len);
	if (r->have_header) {
		char when[64] = "?";
		const time_t t = (time_t)(r->header.start_unix_us / 1000000u);
		struct tm tm;
		if (gmtime_r(&t, &tm))
			strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &tm);
		fprintf(f, "header: format %u, segment %u, robot \"%s\", firmware \"%s\", opened %s (t_us %" PRIu64 ")\n",
			r->header.version, r->header.segment, r->header.robot_id, r->header.firmware_id, when,
			r->header.start_t_us);
	} else {
		fprintf(f, "header: missing or damaged\n");
	}
	fprintf(f, "records: %" PRIu64, s->records);
	for (int k = 1; k < DB_BB_KIND_COUNT_; k++)
		fprintf(f, "  %s %" PRIu64, db_bb_kind_name((uint8_t)k), s->by_kind[k]);
	fprintf(f, "\n");
	if (s->records) {
		const double span = ((double)s->last_t_us - (double)s->first_t_us) * 1e-6;
		fprintf(f, "time: t_us %" PRIu64 " .. %" PRIu64 " (%.3f s)", s->first_t_us, s->last_t_us, span);
		if (span > 0 && s->by_kind[DB_BB_KIND_SNAPSHOT] > 1)
			fprintf(f, ", snapshots at %.1f Hz", (double)(s->by_kind[DB_BB_KIND_SNAPSHOT] - 1) / span);
		fprintf(f, "\n");
	}
	fprintf(f, "damage: %" PRIu64 " bytes skipped in %" PRIu64 " gaps, %" PRIu64 " CRC failures, %" PRIu64
		   " malformed, %" PRIu64 " unknown kind, torn tail: %s\n",
		s->bytes_skipped, s->gaps, s->crc_failures, s->malformed, s->unknown, s->truncated_tail ? "yes" : "no");
}

static FILE *open_out(const char *path)
{
	FILE *f = fopen(path, "w");
	if (!f)
		fprintf(stderr, "divebuddy-blackbox: %s: %s\n", path, strerror(errno));
	return f;
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{"csv", required_argument, NULL, 'c'},	   {"events", required_argument, NULL, 'e'},
		{"png", required_argument, NULL, 'p'},	   {"summary", no_argument, NULL, 's'},
		{"help", no_argument, NULL, 'h'},	   {NULL, 0, NULL, 0},
	};
	const char *csv = NULL, *events = NULL, *png = NULL;
	bool want_summary = false;
	int o;
	while ((o = getopt_long(argc, argv, "c:e:p:sh", opts, NULL)) != -1) {
		switch (o) {
		case 'c': csv = optarg; break;
		case 'e': events = optarg; break;
		case 'p': png = optarg; break;
		case 's': want_summary = true; break;
		case 'h': return usage(stdout, 0);
		default: return usage(stderr, 2);
		}
	}
	if (optind != argc - 1) {
		fprintf(stderr, "divebuddy-blackbox: %s\n", optind >= argc ? "no FILE given" : "more than one FILE given");
		return usage(stderr, 2);
	}
	const char *path = argv[optind];
	if (!csv && !events && !png)
		want_summary = true;
	char events_buf[4096];
	if (csv && !events) {
		size_t n = strlen(csv);
		if (n > 4 && !strcmp(csv + n - 4, ".csv"))
			n -= 4;
		if (snprintf(events_buf, sizeof events_buf, "%.*s-events.csv", (int)n, csv) >= (int)sizeof events_buf) {
			fprintf(stderr, "divebuddy-blackbox: --csv name too long\n");
			return 2;
		}
		events = events_buf;
	}

	struct input in;
	int rc = input_open(&in, path);
	if (rc) {
		fprintf(stderr, "divebuddy-blackbox: %s: %s\n", path, rc == -EINVAL ? "not a regular file" : strerror(-rc));
		return 1;
	}
	/* Pass 1: what is readable, and the time span. */
	struct db_bb_reader r;
	struct db_bb_record rec;
	db_bb_reader_init(&r, in.buf, in.len);
	while (db_bb_reader_next(&r, &rec) == 1) {
	}
	const struct db_bb_reader_stats st = r.stats;
	const bool header = r.have_header;
	int status = 0;
	if (want_summary)
		summary(stdout, path, &in, &r);
	if (!header && !st.records) {
		fprintf(stderr, "divebuddy-blackbox: %s: nothing readable (no valid header, no valid record)\n", path);
		status = 1;
	} else {
		if (!header)
			fprintf(stderr, "divebuddy-blackbox: warning: %s: the file header is missing or damaged\n", path);
		if (st.bytes_skipped || st.crc_failures || st.malformed || st.unknown || st.truncated_tail)
			fprintf(stderr,
				"divebuddy-blackbox: warning: %s: %" PRIu64 " bytes skipped in %" PRIu64 " gaps (%" PRIu64
				" CRC failures, %" PRIu64 " malformed, %" PRIu64 " unknown, torn tail: %s); converted the "
				"%" PRIu64 " valid records\n",
				path, st.bytes_skipped, st.gaps, st.crc_failures, st.malformed, st.unknown,
				st.truncated_tail ? "yes" : "no", st.records);
		if (!st.records)
			fprintf(stderr, "divebuddy-blackbox: warning: %s: no records\n", path);
		if (st.by_kind[DB_BB_KIND_LOST])
			fprintf(stderr, "divebuddy-blackbox: warning: %s: the writer dropped records (see LOST events)\n", path);
	}
	if (status == 0 && (csv || events || png)) {
		/* Pass 2: the outputs. */
		FILE *fc = csv ? open_out(csv) : NULL, *fe = events ? open_out(events) : NULL;
		struct plot *pl = png ? calloc(1, sizeof *pl) : NULL;
		if ((csv && !fc) || (events && !fe) || (png && !pl)) {
			status = 1;
		} else {
			if (fc)
				csv_snapshot_header(fc);
			if (fe)
				csv_event_header(fe);
			if (pl) {
				pl->t0_us = (double)st.first_t_us;
				pl->span_s = fmax(((double)st.last_t_us - (double)st.first_t_us) * 1e-6, 1e-3);
			}
			db_bb_reader_init(&r, in.buf, in.len);
			while (db_bb_reader_next(&r, &rec) == 1) {
				if (rec.kind == DB_BB_KIND_SNAPSHOT) {
					if (fc)
						csv_snapshot(fc, &rec, st.first_t_us);
				} else if (fe) {
					csv_event(fe, &rec, st.first_t_us);
				}
				if (pl)
					plot_add(pl, &rec);
			}
			if ((fc && ferror(fc)) || (fe && ferror(fe)))
				status = 1;
			if (pl) {
				char title[512];
				snprintf(title, sizeof title, "%.200s  robot \"%s\"  firmware \"%s\"  %" PRIu64 " records",
					 path, r.header.robot_id, r.header.firmware_id, st.records);
				if (plot_write(pl, png, title))
					status = 1;
			}
		}
		if (fc && fclose(fc))
			status = 1;
		if (fe && fclose(fe))
			status = 1;
		if (pl)
			free(pl->mark);
		free(pl);
	}
	if (in.map)
		munmap(in.map, in.len);
	if (png)
		cairo_debug_reset_static_data(); /* frees cairo's font caches, so LeakSanitizer sees no leak */
	return status;
}
