// SPDX-License-Identifier: Apache-2.0
// RoboChat lexer, one-pass compiler and interpreter (vision/robochat.h, docs/robochat.md).
#include "robochat.h"

#include <cctype>
#include <utility>

namespace db::vision {

namespace {

struct NameRow {
	const char *name;
	Token tok;
};

Token tk(TokenKind k) { Token t; t.kind = k; return t; }
Token tk_op(Op o) { Token t; t.kind = TokenKind::Operator; t.op = o; return t; }
Token tk_var(Var v) { Token t; t.kind = TokenKind::Variable; t.var = v; return t; }
Token tk_act(Action a) { Token t; t.kind = TokenKind::Action; t.action = a; return t; }

// The canonical names: config/tokens.ini's, then the thesis's commands that tokens.ini has no card
// for yet (Tables 8.3-8.5), so their programs compile.
const std::vector<NameRow> &names()
{
	static const std::vector<NameRow> rows = {
		{"PLUS", tk_op(Op::Plus)}, {"MINUS", tk_op(Op::Minus)}, {"TIMES", tk_op(Op::Times)},
		{"DIVIDE", tk_op(Op::Divide)}, {"LESS", tk_op(Op::Less)}, {"GREATER", tk_op(Op::Greater)},
		{"EQUAL", tk_op(Op::Equal)},
		{"DURATION", tk_var(Var::Duration)}, {"SPEED", tk_var(Var::Speed)},
		{"DEPTH", tk_var(Var::Depth)}, {"HEADING", tk_var(Var::Heading)},
		{"VAR_A", tk_var(Var::VarA)}, {"VAR_B", tk_var(Var::VarB)},
		{"IF", tk(TokenKind::If)}, {"ELSE", tk(TokenKind::Else)}, {"REPEAT", tk(TokenKind::Repeat)},
		{"MACRO", tk(TokenKind::Macro)}, {"RUN_MACRO", tk(TokenKind::RunMacro)},
		{"EXECUTE", tk(TokenKind::Execute)}, {"RESET", tk(TokenKind::Reset)},
		{"YES", tk(TokenKind::Yes)}, {"NO", tk(TokenKind::No)},
		{"FORWARD", tk_act(Action::Forward)}, {"BACKWARD", tk_act(Action::Backward)},
		{"TURN_LEFT", tk_act(Action::TurnLeft)}, {"TURN_RIGHT", tk_act(Action::TurnRight)},
		{"UP", tk_act(Action::Up)}, {"DOWN", tk_act(Action::Down)}, {"HOVER", tk_act(Action::Hover)},
		{"SURFACE", tk_act(Action::Surface)}, {"STOP", tk_act(Action::Stop)},
		{"FOLLOW_DIVER", tk_act(Action::FollowDiver)}, {"TAKE_PICTURE", tk_act(Action::TakePicture)},
		{"GAIT_SWIM", tk_act(Action::GaitSwim)}, {"GAIT_WALK", tk_act(Action::GaitWalk)},
		{"NPICTURE", tk_act(Action::NPicture)}, {"RECORD_VIDEO", tk_act(Action::RecordVideo)},
		{"GPSFIX", tk_act(Action::GpsFix)}, {"GPSBEARING", tk_act(Action::GpsBearing)},
		{"TUNETRACKER", tk_act(Action::TuneTracker)}, {"SWIMCIRCLE", tk_act(Action::SwimCircle)},
		{"POWER_CYCLE", tk_act(Action::PowerCycle)},
	};
	return rows;
}

const char *var_name(Var v)
{
	switch (v) {
	case Var::Duration: return "DURATION";
	case Var::Speed: return "SPEED";
	case Var::Depth: return "DEPTH";
	case Var::Heading: return "HEADING";
	case Var::VarA: return "VAR_A";
	case Var::VarB: return "VAR_B";
	case Var::Count_: return "COUNT";
	}
	return "?";
}

const char *op_name(Op o)
{
	static const char *n[] = {"PLUS", "MINUS", "TIMES", "DIVIDE", "LESS", "GREATER", "EQUAL"};
	return n[int(o)];
}

} // namespace

const std::vector<RoboChatAlias> &robochat_aliases()
{
	// The thesis's names (§3.2.1, Tables 8.1-8.5) where tokens.ini spells the token otherwise.
	static const std::vector<RoboChatAlias> a = {
		{"REVERSE", "BACKWARD"},       {"LEFT", "TURN_LEFT"},     {"RIGHT", "TURN_RIGHT"},
		{"PICTURE", "TAKE_PICTURE"},   {"MOVIE", "RECORD_VIDEO"}, {"FOLLOW", "FOLLOW_DIVER"},
		{"MOVE_FORWARD", "FORWARD"},
	};
	return a;
}

const char *to_string(Action a)
{
	for (const NameRow &r : names())
		if (r.tok.kind == TokenKind::Action && r.tok.action == a)
			return r.name;
	return "?";
}

const char *to_string(Var v) { return var_name(v); }

ParamKind param_kind(Action a)
{
	switch (a) {
	case Action::Forward: case Action::Backward: case Action::TurnLeft: case Action::TurnRight:
	case Action::Up: case Action::Down: case Action::Hover: case Action::FollowDiver:
	case Action::RecordVideo: case Action::SwimCircle:
		return ParamKind::Duration;
	case Action::NPicture:
		return ParamKind::Count;
	default:
		return ParamKind::None;
	}
}

std::vector<std::string> robochat_split(const std::string &text)
{
	const bool commas = text.find(',') != std::string::npos;
	auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
	std::vector<std::string> v;
	std::string t;
	auto flush = [&] {
		size_t a = 0, b = t.size();
		while (a < b && blank(t[a]))
			a++;
		while (b > a && blank(t[b - 1]))
			b--;
		if (b > a)
			v.push_back(t.substr(a, b - a));
		t.clear();
	};
	for (char c : text) {
		if (commas ? c == ',' : blank(c))
			flush();
		else
			t += c;
	}
	flush();
	return v;
}

std::string robochat_join(const std::vector<std::string> &tokens)
{
	std::string s;
	for (const std::string &t : tokens)
		s += (s.empty() ? "" : " ") + t;
	return s;
}

bool robochat_lex(const std::string &raw, Token &out)
{
	// Upper case and spaces as underscores, so the thesis's "TURN LEFT" is TURN_LEFT.
	std::string s;
	for (char c : raw)
		s += c == ' ' ? '_' : char(std::toupper((unsigned char)c));
	if (s.size() == 1 && s[0] >= '0' && s[0] <= '9') {
		out = tk(TokenKind::Digit);
		out.digit = s[0] - '0';
		return true;
	}
	for (const RoboChatAlias &a : robochat_aliases())
		if (s == a.alias) {
			s = a.canonical;
			break;
		}
	for (const NameRow &r : names())
		if (s == r.name) {
			out = r.tok;
			return true;
		}
	return false;
}

std::string Program::listing() const
{
	std::string s;
	auto expr = [](const Expr &e) {
		std::string t;
		for (const ExprItem &i : e) {
			if (!t.empty())
				t += ' ';
			t += i.kind == ExprItem::Literal ? std::to_string(i.value)
			     : i.kind == ExprItem::Load ? std::string(var_name(i.var)) : std::string(op_name(i.op));
		}
		return t;
	};
	for (size_t i = 0; i < code.size(); i++) {
		const Instr &in = code[i];
		s += std::to_string(i) + ": ";
		switch (in.kind) {
		case Instr::Assign: s += std::string(var_name(in.var)) + " := " + expr(in.expr); break;
		case Instr::Command: s += to_string(in.action); break;
		case Instr::JumpIfFalse: s += "unless " + expr(in.expr) + " jump " + std::to_string(in.offset); break;
		case Instr::Jump: s += "jump " + std::to_string(in.offset); break;
		case Instr::LoopBegin: s += "repeat " + expr(in.expr) + " else jump " + std::to_string(in.offset); break;
		case Instr::LoopEnd: s += "loop " + std::to_string(in.offset); break;
		}
		s += '\n';
	}
	return s;
}

// ---- compiler ----

namespace {

struct Fail {
	RoboChatError e;
};

// An operand waiting on the compile-time stack: an expression, its type, and whether it is a bare
// variable (which is what makes `value VARIABLE` an assignment).
struct Item {
	enum Type { Num, Bool } type = Num;
	bool bare_var = false;
	Var var = Var::Duration;
	Expr expr;
	int digits = 0; // a literal still being typed: how many digits so far
	bool literal() const { return expr.size() == 1 && expr[0].kind == ExprItem::Literal; }
};

// The statement whose number may still follow it (thesis Tables 8.3-8.5: FORWARD, 9).
struct Open {
	enum Kind { None, Cmd, RunMacro, MacroNumber } kind = None;
	Action action = Action::Stop;
	bool wants_value = false;
	bool has_value = false;
	Item value;
	int position = -1;
	std::string token;
};

struct Frame {
	enum Kind { IfThen, IfThenDone, Else, Repeat } kind = IfThen;
	size_t patch = 0; // the JumpIfFalse, Jump or LoopBegin to patch
	int position = -1;
	std::string token;
};

} // namespace

struct RoboChatCompiler::Impl {
	RoboChatParams p;
	std::map<int, std::vector<Instr>> macros;  // committed: defined by an executed program
	// The program being entered.
	std::vector<std::string> toks;
	std::map<int, std::vector<Instr>> pending; // defined in this program
	std::vector<Instr> main;
	std::vector<Instr> mcode;
	bool in_macro = false;
	int macro_number = -1;
	int macro_position = -1;
	std::vector<Item> stack;
	bool prev_digit = false;
	Open open;
	std::vector<Frame> frames;
	int pos = 0;
	std::string tok;

	void clear_program()
	{
		toks.clear();
		pending.clear();
		main.clear();
		mcode.clear();
		in_macro = false;
		macro_number = -1;
		stack.clear();
		prev_digit = false;
		open = Open{};
		frames.clear();
	}

	[[noreturn]] void fail(const std::string &msg, int at = -1, const std::string &t = "")
	{
		throw Fail{{at < 0 ? pos : at, at < 0 ? tok : t, msg}};
	}

	std::vector<Instr> &cur() { return in_macro ? mcode : main; }

	void emit(Instr in)
	{
		if (main.size() + mcode.size() + 1 > p.max_instructions)
			fail("program too long (more than " + std::to_string(p.max_instructions) + " instructions)");
		cur().push_back(std::move(in));
	}

	Instr make(Instr::Kind k, int at, const std::string &t)
	{
		Instr in;
		in.kind = k;
		in.position = at;
		in.token = t;
		return in;
	}

	// A statement has been emitted: it may be the body an IF, ELSE or REPEAT was waiting for.
	void statement_done()
	{
		while (!frames.empty()) {
			Frame &f = frames.back();
			std::vector<Instr> &c = cur();
			if (f.kind == Frame::IfThen) {
				f.kind = Frame::IfThenDone; // closed by the next token unless it is ELSE
				return;
			}
			if (f.kind == Frame::Else) {
				c[f.patch].offset = int(c.size() - f.patch);
			} else if (f.kind == Frame::Repeat) {
				Instr end = make(Instr::LoopEnd, f.position, f.token);
				end.offset = int(f.patch + 1) - int(c.size());
				emit(std::move(end));
				c[f.patch].offset = int(c.size() - f.patch);
			} else {
				return;
			}
			frames.pop_back(); // the IF/REPEAT statement is complete: maybe an outer body
		}
	}

	// The token is not ELSE: every IF whose then-part is complete is complete.
	void close_then_done()
	{
		while (!frames.empty() && frames.back().kind == Frame::IfThenDone) {
			std::vector<Instr> &c = cur();
			c[frames.back().patch].offset = int(c.size() - frames.back().patch);
			frames.pop_back();
			statement_done();
		}
	}

	void emit_assign(Var v, const Item &src, int at, const std::string &t)
	{
		if (src.type != Item::Num)
			fail(std::string("type mismatch: ") + var_name(v) + " takes a number, not a condition", at, t);
		Instr in = make(Instr::Assign, at, t);
		in.var = v;
		in.expr = src.expr;
		emit(std::move(in));
	}

	int macro_number_of(const Item &v, const std::string &what)
	{
		if (!v.literal())
			fail(what + " takes a number made of digits, not an expression", open.position, open.token);
		return int(v.expr[0].value);
	}

	// The open statement is complete: emit it.
	void finalize_open()
	{
		Open o = std::move(open);
		open = Open{};
		if (o.kind == Open::None)
			return;
		if (o.kind == Open::MacroNumber) {
			if (o.has_value)
				macro_number = macro_number_of(o.value, "MACRO");
			return;
		}
		if (o.kind == Open::RunMacro) {
			if (!o.has_value)
				fail("RUN_MACRO without its macro number", o.position, o.token);
			open = o; // for the error's position
			int n = macro_number_of(o.value, "RUN_MACRO");
			open = Open{};
			const std::vector<Instr> *body = nullptr;
			auto pit = pending.find(n);
			if (pit != pending.end())
				body = &pit->second;
			else if (auto it = macros.find(n); it != macros.end())
				body = &it->second;
			if (!body)
				fail("macro " + std::to_string(n) + " is not defined", o.position, o.token);
			if (main.size() + mcode.size() + body->size() > p.max_instructions)
				fail("program too long (more than " + std::to_string(p.max_instructions) +
				     " instructions with macros inlined)", o.position, o.token);
			// Relative jumps: the body is copied as it is.
			std::vector<Instr> copy = *body;
			for (Instr &in : copy)
				cur().push_back(std::move(in));
			statement_done();
			return;
		}
		ParamKind pk = param_kind(o.action);
		if (o.has_value) {
			if (o.value.type != Item::Num)
				fail(std::string("type mismatch: ") + to_string(o.action) + " takes a number, not a condition",
				     o.position, o.token);
			// The command's number sets its shared parameter, which later commands then share.
			emit_assign(pk == ParamKind::Count ? Var::Count_ : Var::Duration, o.value, o.position, o.token);
		}
		Instr in = make(Instr::Command, o.position, o.token);
		in.action = o.action;
		emit(std::move(in));
		statement_done();
	}

	bool takes_prefix(const Token &t) const
	{
		return (t.kind == TokenKind::Action && param_kind(t.action) != ParamKind::None) ||
		       t.kind == TokenKind::RunMacro || (t.kind == TokenKind::Macro && !in_macro);
	}

	// A statement-starting token: settle what is waiting, then start the new statement.
	void boundary(const Token &t)
	{
		Item carry;
		bool has_carry = false;
		Item operand;
		if (t.kind == TokenKind::If || t.kind == TokenKind::Repeat) {
			const char *what = t.kind == TokenKind::If ? "IF without its condition" : "REPEAT without its count";
			if (stack.empty())
				fail(what);
			if (stack.size() > 1)
				fail(std::string(t.kind == TokenKind::If ? "IF" : "REPEAT") +
				     " takes one operand; " + std::to_string(stack.size()) + " values are waiting");
			operand = stack.back();
			stack.clear();
			if (t.kind == TokenKind::If && operand.type != Item::Bool)
				fail("type mismatch: IF needs a condition (LESS, GREATER or EQUAL), not a number");
			if (t.kind == TokenKind::Repeat && operand.type != Item::Num)
				fail("type mismatch: REPEAT needs a count, not a condition");
			finalize_open();
		} else if (stack.empty()) {
			finalize_open();
		} else if (stack.size() == 1) {
			Item v = stack.back();
			stack.clear();
			if (v.type != Item::Num)
				fail("type mismatch: a condition is only used by IF");
			if (open.kind != Open::None && open.wants_value && !open.has_value) {
				open.value = v;
				open.has_value = true;
				finalize_open();
			} else {
				finalize_open();
				if (!takes_prefix(t))
					fail("a number with nowhere to go: this token takes no number");
				carry = v;
				has_carry = true;
			}
		} else if (stack.size() == 2) {
			Item a = stack[0], b = stack[1];
			stack.clear();
			finalize_open();
			if (t.kind != TokenKind::Else)
				close_then_done();
			// RPN `value VARIABLE`, or the thesis's `DEPTH, 10` (Table 8.2).
			if (b.bare_var)
				emit_assign(b.var, a, pos, tok);
			else if (a.bare_var)
				emit_assign(a.var, b, pos, tok);
			else
				fail("two values and no operator or variable to take them");
			statement_done();
		} else {
			fail(std::to_string(stack.size()) + " values are waiting: an operator is missing");
		}
		if (t.kind == TokenKind::Else) {
			if (frames.empty() || frames.back().kind != Frame::IfThenDone)
				fail("ELSE without IF and its statement");
		} else {
			close_then_done();
		}

		switch (t.kind) {
		case TokenKind::Action:
			open.kind = Open::Cmd;
			open.action = t.action;
			open.wants_value = param_kind(t.action) != ParamKind::None;
			open.has_value = has_carry;
			open.value = carry;
			open.position = pos;
			open.token = tok;
			break;
		case TokenKind::RunMacro:
			open.kind = Open::RunMacro;
			open.wants_value = true;
			open.has_value = has_carry;
			open.value = carry;
			open.position = pos;
			open.token = tok;
			break;
		case TokenKind::Macro:
			if (in_macro) {
				if (!frames.empty())
					fail(frames.back().token + " inside the macro has no statement", frames.back().position,
					     frames.back().token);
				if (macro_number < 0)
					fail("MACRO without its number", macro_position, "MACRO");
				pending[macro_number] = std::move(mcode);
				mcode.clear();
				in_macro = false;
				macro_number = -1;
			} else {
				if (!frames.empty())
					fail("a macro definition cannot be the statement of IF, ELSE or REPEAT");
				in_macro = true;
				mcode.clear();
				macro_position = pos;
				macro_number = -1;
				if (has_carry) {
					open.position = pos;
					open.token = tok;
					macro_number = macro_number_of(carry, "MACRO");
					open = Open{};
				} else {
					open.kind = Open::MacroNumber;
					open.wants_value = true;
					open.position = pos;
					open.token = tok;
				}
			}
			break;
		case TokenKind::If: {
			Instr in = make(Instr::JumpIfFalse, pos, tok);
			in.expr = operand.expr;
			emit(std::move(in));
			frames.push_back({Frame::IfThen, cur().size() - 1, pos, tok});
			break;
		}
		case TokenKind::Else: {
			emit(make(Instr::Jump, pos, tok));
			std::vector<Instr> &c = cur();
			Frame &f = frames.back();
			c[f.patch].offset = int(c.size() - f.patch);
			f.kind = Frame::Else;
			f.patch = c.size() - 1;
			f.position = pos;
			f.token = tok;
			break;
		}
		case TokenKind::Repeat: {
			Instr in = make(Instr::LoopBegin, pos, tok);
			in.expr = operand.expr;
			emit(std::move(in));
			frames.push_back({Frame::Repeat, cur().size() - 1, pos, tok});
			break;
		}
		default:
			break;
		}
	}

	void push(Item it)
	{
		if (stack.size() >= p.max_stack)
			fail("expression too long (more than " + std::to_string(p.max_stack) + " operands waiting)");
		stack.push_back(std::move(it));
	}

	FeedResult step(const Token &t)
	{
		FeedResult r;
		// A number just completed right after a statement that takes one is that statement's
		// (FORWARD, 9), whatever follows: else MACRO, 1, VAR_A, ... would read 1 as an operand.
		if (t.kind != TokenKind::Digit && prev_digit && open.kind != Open::None && open.wants_value &&
		    !open.has_value && stack.size() == 1 && stack[0].digits > 0) {
			open.value = stack[0];
			open.has_value = true;
			stack.clear();
		}
		switch (t.kind) {
		case TokenKind::Digit:
			if (prev_digit && !stack.empty() && stack.back().digits > 0) {
				Item &it = stack.back();
				if (++it.digits > p.max_digits)
					fail("number has more than " + std::to_string(p.max_digits) + " digits");
				it.expr[0].value = it.expr[0].value * 10 + t.digit;
			} else {
				Item it;
				it.digits = 1;
				ExprItem e;
				e.kind = ExprItem::Literal;
				e.value = t.digit;
				e.position = pos;
				it.expr.push_back(e);
				push(std::move(it));
			}
			break;
		case TokenKind::Variable: {
			Item it;
			it.bare_var = true;
			it.var = t.var;
			ExprItem e;
			e.kind = ExprItem::Load;
			e.var = t.var;
			e.position = pos;
			it.expr.push_back(e);
			push(std::move(it));
			break;
		}
		case TokenKind::Operator: {
			if (stack.size() < 2)
				fail(std::string("stack underflow: ") + op_name(t.op) + " needs two operands, " +
				     std::to_string(stack.size()) + " waiting");
			Item b = stack.back();
			stack.pop_back();
			Item a = stack.back();
			stack.pop_back();
			if (a.type != Item::Num || b.type != Item::Num)
				fail(std::string("type mismatch: ") + op_name(t.op) + " takes numbers, not conditions");
			Item r2;
			r2.type = t.op >= Op::Less ? Item::Bool : Item::Num;
			r2.expr = std::move(a.expr);
			r2.expr.insert(r2.expr.end(), b.expr.begin(), b.expr.end());
			ExprItem e;
			e.kind = ExprItem::Binop;
			e.op = t.op;
			e.position = pos;
			r2.expr.push_back(e);
			stack.push_back(std::move(r2));
			break;
		}
		case TokenKind::Execute: {
			boundary(t);
			if (in_macro)
				fail("MACRO definition not closed (a second MACRO ends it)", macro_position, "MACRO");
			if (!frames.empty())
				fail(frames.back().token + " without its statement", frames.back().position, frames.back().token);
			r.kind = FeedResult::Executed;
			r.program.code = std::move(main);
			for (auto &m : pending)
				macros[m.first] = std::move(m.second);
			clear_program();
			return r;
		}
		default:
			boundary(t);
			break;
		}
		prev_digit = t.kind == TokenKind::Digit;
		return r;
	}
};

RoboChatCompiler::RoboChatCompiler(const RoboChatParams &p) : impl_(new Impl)
{
	impl_->p = p;
}

RoboChatCompiler::~RoboChatCompiler() = default;

void RoboChatCompiler::reset() { impl_->clear_program(); }

const std::vector<std::string> &RoboChatCompiler::tokens_so_far() const { return impl_->toks; }

bool RoboChatCompiler::macro_defined(int n) const { return impl_->macros.count(n) != 0; }

FeedResult RoboChatCompiler::feed(const std::string &token)
{
	Impl &m = *impl_;
	FeedResult r;
	Token t;
	m.pos = int(m.toks.size());
	m.tok = token;
	if (!robochat_lex(token, t)) {
		r.kind = FeedResult::Error;
		r.error = {m.pos, token, "unknown token"};
		m.clear_program();
		return r;
	}
	if (t.kind == TokenKind::Yes || t.kind == TokenKind::No) {
		r.kind = FeedResult::Answer;
		r.answer = t.kind == TokenKind::Yes;
		return r;
	}
	if (t.kind == TokenKind::Reset) {
		m.clear_program();
		r.kind = FeedResult::Reset;
		return r;
	}
	m.toks.push_back(token);
	try {
		return m.step(t);
	} catch (const Fail &f) {
		// A program with a mistake in it is discarded, as the thesis's RESET would: keeping half of
		// it could leave a state no further token completes (an undefined macro's call).
		m.clear_program();
		r.kind = FeedResult::Error;
		r.error = f.e;
		return r;
	}
}

bool robochat_compile(const std::vector<std::string> &tokens, Program &out, RoboChatError &err,
		      const RoboChatParams &p)
{
	RoboChatCompiler c(p);
	for (const std::string &t : tokens) {
		FeedResult r = c.feed(t);
		if (r.kind == FeedResult::Error) {
			err = r.error;
			return false;
		}
		if (r.kind == FeedResult::Executed) {
			out = std::move(r.program);
			return true;
		}
	}
	err = {int(c.tokens_so_far().size()), "", "the program has no EXECUTE"};
	return false;
}

// ---- interpreter ----

RoboChatInterpreter::RoboChatInterpreter(const RoboChatParams &p) : p_(p), count_(p.initial_count)
{
	for (int i = 0; i < int(Var::Count_); i++)
		vars_[i] = p.initial[i];
}

bool RoboChatInterpreter::run(const Program &prog, RobotActions &robot, RoboChatError &err, uint64_t *steps)
{
	int64_t vars[int(Var::Count_)];
	for (int i = 0; i < int(Var::Count_); i++)
		vars[i] = vars_[i];
	int64_t count = count_;
	uint64_t n = 0;
	// Dry run first: deterministic, so a program that would fail fails before the robot moves.
	if (!exec(prog, nullptr, vars, count, err, n)) {
		if (steps)
			*steps = n;
		return false;
	}
	n = 0;
	bool ok = exec(prog, &robot, vars_, count_, err, n);
	if (steps)
		*steps = n;
	return ok;
}

bool RoboChatInterpreter::exec(const Program &prog, RobotActions *robot, int64_t *vars, int64_t &count,
			       RoboChatError &err, uint64_t &steps) const
{
	const std::vector<Instr> &code = prog.code;
	std::vector<int64_t> loops;
	const Instr *in = nullptr;
	auto bad = [&](const std::string &msg) {
		err = {in ? in->position : -1, in ? in->token : "", msg};
		return false;
	};
	auto eval = [&](const Expr &e, int64_t &out) {
		int64_t st[64];
		size_t sp = 0;
		for (const ExprItem &x : e) {
			if (x.kind == ExprItem::Binop) {
				if (sp < 2)
					return bad("malformed expression");
				int64_t b = st[--sp], a = st[--sp], r = 0;
				switch (x.op) {
				// Checked, because set() may put any value in a variable.
				case Op::Plus:
					if (__builtin_add_overflow(a, b, &r))
						return err = {x.position, "PLUS", "value out of range"}, false;
					break;
				case Op::Minus:
					if (__builtin_sub_overflow(a, b, &r))
						return err = {x.position, "MINUS", "value out of range"}, false;
					break;
				case Op::Times:
					if (__builtin_mul_overflow(a, b, &r))
						return err = {x.position, "TIMES", "value out of range"}, false;
					break;
				case Op::Divide:
					if (b == 0)
						return err = {x.position, "DIVIDE", "division by zero"}, false;
					if (a == INT64_MIN && b == -1)
						return err = {x.position, "DIVIDE", "value out of range"}, false;
					r = a / b;
					break;
				case Op::Less: r = a < b; break;
				case Op::Greater: r = a > b; break;
				case Op::Equal: r = a == b; break;
				}
				if (r > p_.max_value || r < -p_.max_value)
					return err = {x.position, op_name(x.op), "value out of range"}, false;
				st[sp++] = r;
			} else {
				if (sp >= 64)
					return bad("malformed expression");
				if (x.kind == ExprItem::Literal)
					st[sp++] = x.value;
				else if (int(x.var) >= 0 && x.var < Var::Count_)
					st[sp++] = vars[int(x.var)];
				else
					return bad("malformed expression");
			}
		}
		if (sp != 1)
			return bad("malformed expression");
		out = st[0];
		return true;
	};
	size_t pc = 0;
	while (pc < code.size()) {
		in = &code[pc];
		if (++steps > p_.max_steps)
			return bad("step limit (" + std::to_string(p_.max_steps) + " instructions) reached");
		int64_t v = 0;
		long next = long(pc) + 1;
		switch (in->kind) {
		case Instr::Assign:
			if (!eval(in->expr, v))
				return false;
			if (in->var == Var::Count_)
				count = v;
			else if (int(in->var) >= 0 && in->var < Var::Count_)
				vars[int(in->var)] = v;
			else
				return bad("malformed instruction");
			break;
		case Instr::Command: {
			Command c;
			c.action = in->action;
			c.position = in->position;
			c.speed = vars[int(Var::Speed)];
			c.depth_m = vars[int(Var::Depth)];
			c.heading_deg = vars[int(Var::Heading)];
			ParamKind pk = param_kind(in->action);
			if (pk == ParamKind::Duration) {
				int64_t u = vars[int(Var::Duration)];
				if (u < 0 || u > p_.max_duration_units)
					return bad("DURATION " + std::to_string(u) + " outside 0.." +
						   std::to_string(p_.max_duration_units));
				c.duration_s = double(u) * p_.duration_unit_s;
			} else if (pk == ParamKind::Count) {
				if (count < 0 || count > p_.max_count)
					return bad("count " + std::to_string(count) + " outside 0.." + std::to_string(p_.max_count));
				c.count = count;
			}
			if (robot)
				robot->command(c);
			break;
		}
		case Instr::JumpIfFalse:
			if (!eval(in->expr, v))
				return false;
			if (!v)
				next = long(pc) + in->offset;
			break;
		case Instr::Jump:
			next = long(pc) + in->offset;
			break;
		case Instr::LoopBegin:
			if (!eval(in->expr, v))
				return false;
			if (v < 0 || v > p_.max_repeat)
				return bad("REPEAT count " + std::to_string(v) + " outside 0.." + std::to_string(p_.max_repeat));
			if (v == 0)
				next = long(pc) + in->offset;
			else if (loops.size() >= code.size())
				return bad("malformed program");
			else
				loops.push_back(v);
			break;
		case Instr::LoopEnd:
			if (loops.empty())
				return bad("malformed program: loop end without its start");
			if (--loops.back() > 0)
				next = long(pc) + in->offset;
			else
				loops.pop_back();
			break;
		}
		if (next < 0 || next > long(code.size()))
			return bad("malformed program: jump outside it");
		pc = size_t(next);
	}
	return true;
}

} // namespace db::vision
