"""Lip-sync beyond English: every symbol eSpeak NG emits for 16 languages maps onto the phone set.

For each language a corpus in its own script is spoken by the espeak backend (phoneme
events with audio) and phonemized by phonemizer (silent mode); every symbol must be in
rules/phonemes.toml (no warning, no fallback phone), and the language's rounded vowels
must set off the paper's rounding rules on a s/t/k/d before them.
"""

import json

import numpy as np
import pytest

from expressive_speech.core import RuleBook, Settings, animate, perform, speak
from expressive_speech.core.cli import main
from expressive_speech.core.speech.phonemize import phonemize_words
from expressive_speech.core.visemes import MOUTH_SHAPES

# A few dozen varied sentences and words per language, chosen to make eSpeak emit the
# language's vowels, diphthongs, nasal vowels, palatal/retroflex/uvular consonants,
# geminates, tones … (and a few loanwords, which eSpeak may read with another voice).
CORPORA = {
    "en-us": """
The quick brown fox jumps over the lazy dog. She sells sea shells by the sea shore.
How now, brown cow? Are you sure the poor tourist is here near the pier?
Thirty thousand feathers thrive on the throat of a thrush. Judge the vision of the measure.
I wonder whether the weather will be warm in Worcester on Wednesday.
The butter is better than the bitter batter. Little bottles of water in the city.
Would you hire a tired choir for the fire? Our hour of power is sour.
Button, mountain, kitten, cotton and a garden of roses. Which witch watched the wheel?
loch, genre, beige, azure, jalapeño, café, naïve, Dvořák, Llanelli, uh-oh, idea, media, area.
""",
    "en-gb": """
The quick brown fox jumps over the lazy dog. She sells sea shells by the sea shore.
Can't you ask the aunt for a glass of water after the bath? Dance in the park at half past four.
Here, there and everywhere; the poor tourist was sure of the cure. Hot pot, lot, got, dog, cloth.
Thirty thousand feathers thrive on the throat of a thrush. Judge the vision of the measure.
I wonder whether the weather will be warm in Worcester on Wednesday.
Little bottles of water in the city. Our hour of power is sour. Fire, tyre, higher, lower, flower.
Button, mountain, kitten, cotton and a garden of roses. Beard, weird, fair, bear, tour, poor.
loch, genre, beige, azure, café, naïve, Llanelli, uh-oh, idea, media, area, nuclear, curious.
""",
    "es": """
El perro de San Roque no tiene rabo porque Ramón Ramírez se lo ha cortado.
Todo el mundo quiere ser feliz. ¿Dónde está la biblioteca? Me gusta mucho el chocolate.
Tres tristes tigres tragaban trigo en un trigal. La lluvia en Sevilla es una maravilla.
El niño pequeño come una manzana y bebe agua. Mañana vamos a la playa con mis amigos.
Jorge y Javier juegan al fútbol en el jardín. Hoy hace mucho calor; ¿quieres un helado?
Guerra, guitarra, pingüino, cigüeña, zapato, cielo, queso, yema, llave, hielo, huevo.
Buenos días, señor. Gracias por todo. Ciudad, usted, verdad, Madrid, abogado, lago, dedo.
Extraño, examen, taxi, México, Xavier, whisky, kilo, fuego, Europa, auto, reina, hoy, muy.
""",
    "fr": """
Bonjour tout le monde. Je voudrais un café au lait, s'il vous plaît.
Tu as vu la lune? Les enfants jouent dans le jardin. Un bon vin blanc.
Le chat dort sur le canapé. Où est la gare? Il fait beau aujourd'hui.
Deux œufs, un peu de beurre et une fleur pour ma sœur. Le cœur a ses raisons.
Huit huîtres, lui, nuit, pluie, fruit, juin. Gentil, fille, famille, soleil, travail, paille.
Champagne, montagne, agneau, ligne. Rouge, jaune, vert, bleu, brun, parfum, lundi.
Zéro, onze, rose, zoo, Xavier, taxi, examen, oignon, parking, camping, week-end.
Pourquoi pas? Vingt et un, cent, mille, quatre-vingt-dix. Tout, tous, toujours, doux, genou.
""",
    "de": """
Guten Morgen! Wie geht es Ihnen? Die Tür ist zu. Das ist gut.
Fünf Brüder übten über Mittag. Schöne Grüße aus München. Hören und sehen.
Ich möchte ein Stück Kuchen und zwei Tassen Kaffee. Zwölf Boxkämpfer jagen Viktor quer über den Sylter Deich.
Das Mädchen lacht. Ich bin nicht hier. Nacht, Bach, Buch, auch, doch. Milch, Licht, Kirche.
Ein Eichhörnchen sitzt auf dem Baum. Heute, Leute, Häuser, Freude, Feuer, Mauer.
Straße, Fluss, Pfeffer, Apfel, Zug, Zeit, Katze, Sprache, Stadt, Strom, Spiel, springen.
Der Vater, die Mutter, der Bruder, die Schwester, die Kinder. Wasser, besser, Wetter.
Jahr, ja, Junge, Journalist, Genie, Orange, Chef, Chance, Vase, Vogel, Quelle, Pferd.
""",
    "it": """
Buongiorno, come stai? Tutto bene, grazie. Dove si trova la stazione?
Il gatto dorme sul divano. Mi piace molto la pizza e la pasta.
Gli gnocchi sono buoni. La famiglia mangia insieme. Figlio, foglia, aglio, moglie.
Ciao, cena, cielo, gelato, giorno, giallo, scena, sciarpa, pesce, ghiaccio, chiesa.
Zucchero, pizza, ragazzo, mezzo, zero, azzurro. Notte, fatto, bello, nonno, mamma, cappello.
Uomo, uovo, buono, fuoco, tuo, suo, duomo, sole, cuore, tutto, torre, Roma, Torino.
Perché no? Città, caffè, università, più, però. Quattro, quindici, guerra, acqua.
Il treno arriva alle otto. Studiamo l'italiano ogni giorno. Erba, rosa, casa, sposa.
""",
    "pt-br": """
Bom dia! Como você está? Tudo bem, obrigado. Onde fica a estação?
O gato dorme no sofá. Eu gosto muito de pão com manteiga e café.
Não, mão, pão, irmão, cão, mãe, põe, limões, bem, também, sim, som, um, algum.
Tio, tia, dia, de, tarde, noite, leite, gente, cidade, verdade, muito, difícil.
Chave, chuva, chocolate, janela, jogo, gelo, rato, carro, rua, porta, mar, amor.
Filho, mulher, trabalho, senhor, banho, ninho, vinho, molho, Brasil, Portugal, sol.
Exemplo, táxi, peixe, caixa, casa, zero, Rio de Janeiro, São Paulo, futebol.
A menina come uma maçã. O avô e a avó. Você quer ir à praia amanhã?
""",
    "nl": """
Goedemorgen! Hoe gaat het met je? Het gaat goed, dank je wel.
De kat slaapt op de bank. Ik hou van kaas en brood. Wij gaan naar huis.
Schip, school, schrijven, Scheveningen, gracht, lachen, goed, regen, morgen.
Huis, muis, uit, buiten, ui, duif, kruis. Reus, neus, deur, leuk, beuk.
Ijs, tijd, mijn, rijden, trein, klein, eind. Boek, koe, hoed, goed, voet, moeder.
Vuur, muur, duur, u, nu, uur, zuur. Oud, koud, hout, goud, fout, blauw, vrouw.
Water, vader, zomer, winter, zee, vis, wat, wind, jij, ja, jongen, hond, pen.
Tuin, tuinman, buurman, zoon, boom, maan, man, kopje thee, Amsterdam, Rotterdam.
""",
    "pl": """
Dzień dobry! Jak się masz? Dziękuję, dobrze. Gdzie jest dworzec?
W Szczebrzeszynie chrząszcz brzmi w trzcinie. Stół z powyłamywanymi nogami.
Cześć, ćma, ciocia, dziecko, dżem, dzwon, źle, żaba, rzeka, szkoła, czas, chleb.
Ręka, mąka, wąs, zęby, pięć, ząb, mąż, jeż, gęś, książka, pieniądze.
Łódź, łóżko, mały, był, dół, góra, rura, trzy, cztery, sześć, siedem, osiem.
Tu, tutaj, duży, kot, dom, ogród, sok, sto, stół, suchy, gruszka, jabłko.
Niebo, koń, dzień, nić, Kraków, Gdańsk, Wrocław, Polska, herbata, kawa, woda.
Mój syn lubi czytać książki. Wszyscy ludzie rodzą się wolni i równi.
""",
    "ru": """
Здравствуйте! Как дела? Спасибо, хорошо. Где находится вокзал?
Ту, туда, тут, дом, кот, сок, стол, суп, сумка, тоже, только, дорога, город.
Щи, щука, борщ, ещё, жук, жена, шапка, шум, чай, час, чистый, цирк, цветок.
Мышь, сыр, быть, вы, ты, рыба, мы. Ёлка, ёж, мёд, лёд, тётя, юбка, люди, яблоко.
Хлеб, хорошо, мягкий, сядь, день, пять, мать, брат, сестра, отец, мама, папа.
Я люблю читать книги. Мальчик играет в футбол. Девочка пьёт молоко.
Москва, Россия, Петербург, солнце, здравствуй, счастье, объявление, подъезд, разъезд.
Белый, синий, красный, зелёный, чёрный, жёлтый, серый, вечер, утро, ночь.
""",
    "tr": """
Günaydın! Nasılsınız? Teşekkür ederim, iyiyim. İstasyon nerede?
Tuz, tüp, göz, söz, gül, üzüm, köpek, öğretmen, türk, Türkiye, İstanbul, Ankara.
Kız, ışık, kapı, ılık, sıcak, soğuk, dağ, ağaç, yağmur, çocuk, çay, şeker, şu.
Kitap okuyorum. Bugün hava çok güzel. Ev, okul, deniz, gece, gündüz, kedi.
Jandarma, garaj, hafta, haber, rüzgar, yüz, dört, beş, altı, yedi, sekiz, dokuz.
Bir, iki, üç, on, yüz, bin. Lokanta, lale, kalem, kol, gelin, gül, göl, kül.
Merhaba, hoşça kal, güle güle. Sabah, akşam, öğle, ekmek, peynir, zeytin, su.
Ben türkçe öğreniyorum. Siz nereden geliyorsunuz? Otobüs durağı burada mı?
""",
    "sv": """
God morgon! Hur mår du? Tack, bra. Var ligger stationen?
Sju sjösjuka sjömän sköttes av sju sköna sjuksköterskor. Skjorta, sked, stjärna, sjuk.
Kyrka, kök, tjugo, kjol, chans, choklad, barn, bord, först, kort, Lars, fors.
Hus, ut, du, nu, sju, fru, full, bussen, sol, stor, bo, ko, god, rot, tolv.
Yxa, by, ny, syster, lys, fyra, öl, smör, höra, öra, för, dörr, blöt, söt.
Äpple, äta, här, där, säng, väg, mat, glad, dag, tal, katt, hatt, gata.
Flicka, pojke, mamma, pappa, bror, hund, vatten, mjölk, ljus, hjälp, gärna.
Jag talar svenska. Det regnar i Göteborg. Stockholm, Uppsala, Malmö, midsommar.
""",
    "hi": """
नमस्ते! आप कैसे हैं? मैं ठीक हूँ, धन्यवाद। स्टेशन कहाँ है?
मेरा नाम राम है। यह मेरा घर है। मुझे पानी चाहिए। भारत एक बड़ा देश है।
कमल, खाना, गाना, घड़ी, चाय, छाता, जल, झंडा, टमाटर, ठंडा, डमरू, ढोल, तारा, थाली।
दूध, धूप, नदी, पानी, फल, बकरी, भालू, मछली, यात्रा, रोटी, लड़का, वर्षा, शेर, सूरज, हाथी।
ऋषि, क्षमा, त्रिशूल, ज्ञान, फ़ोन, ज़रूर, ख़त, ग़ज़ल, क़लम, सड़क, पढ़ना।
तू, तुम, दो, सो, टोपी, तोता, दोस्त, सुबह, शाम, रात, आज, कल, हिन्दी, उर्दू।
बच्चे स्कूल जाते हैं। हम खाना खा रहे हैं। गंगा, चाँद, हँसी, संगीत, कंधा, अंडा।
औरत, और, ऐनक, ईख, ऊन, ओस, इमली, उल्लू, एक, अनार, आम।
""",
    "ja": """
おはようございます。こんにちは。ありがとうございます。すみません。
今日は天気がいいですね。私は学生です。東京に住んでいます。
とても、ところ、ともだち、つくえ、すし、ふじさん、ひと、はし、しんぶん、ちず。
カタカナ、ひらがな、漢字、日本語、コーヒー、テレビ、パン、ラーメン、ビール。
きゃく、きょう、しゃしん、じゅう、ちゃ、にゅう、ひゃく、みょう、りょこう、ぎゅうにゅう。
がっこう、きって、ざっし、いっぱい、せんせい、さんぽ、てんき、げんき、おんな。
さくら、やま、かわ、うみ、そら、つき、ほし、ゆき、あめ、かぜ、ぞう、でんわ、どうぞ。
ヴァイオリン、ファン、ティー、ディスク、ウィンドウ、フォーク、チェック、シェフ。
""",
    "cmn": """
你好！你叫什么名字？我是学生。谢谢你，再见。
今天天气很好。我喜欢吃中国菜。北京是中国的首都。
妈麻马骂，四十是四十，十四是十四。吃饭，喝水，睡觉，说话，出去，知道。
绿色，女儿，去哪里，雨，鱼，月亮，学习，音乐，选择，军队，需要，全部。
日本，人民，热，让，肉，如果，软，老师，上海，水果，茶，车，春天，窗户。
欢迎，光明，黄色，王，五，我们，文化，问题，晚上，外面，为什么，对不起。
哥哥，姐姐，弟弟，妹妹，爷爷，奶奶，朋友，东西，工作，公司，红色，快乐，短信，春节。
二，耳朵，自己，词典，四，丝，资料，次，早上，家人，谢谢，小心，六月，听说，云南，远方，国家，对了，光明，老翁。
""",
    "ko": """
안녕하세요! 감사합니다. 만나서 반갑습니다. 화장실이 어디예요?
저는 학생입니다. 한국어를 공부해요. 오늘 날씨가 좋아요. 서울은 큰 도시입니다.
가방, 까치, 카메라, 다리, 따다, 타다, 바다, 빵, 파도, 자다, 짜다, 차, 사람, 싸다.
하나, 둘, 셋, 넷, 다섯, 여섯, 일곱, 여덟, 아홉, 열, 백, 천, 만.
우유, 두부, 토끼, 도토리, 구두, 수박, 의자, 외국, 위, 웨이터, 왜, 와요, 뭐, 쉬워요.
음식, 은행, 어머니, 아버지, 언니, 오빠, 눈, 물, 불, 별, 달, 꽃, 밥, 김치, 국수.
없어요, 읽다, 닭, 앉다, 많이, 좋다, 넣다, 학교, 독립, 신라, 국물, 부엌.
""",
}

LANGUAGES = list(CORPORA)
# phonemizer knows French only as fr-fr (the espeak backend resolves "fr" itself)
PHONEMIZER_CODE = {"fr": "fr-fr"}

# Sounds English lacks that the corpus must make eSpeak say (so the language really was
# spoken, not spelt out with another voice), and the phone each must map to.
EXPECTED = {
    "en-us": {"ɚ": "er", "ɾ": "dx", "ʔ": "q"},
    "en-gb": {"ɒ": "aa", "əʊ": "ow"},
    "es": {"ɲ": "ny", "ʎ": "ly", "β": "bh", "ɣ": "x", "ʝ": "y", "r": "rr", "θ": "th"},
    "fr": {"y": "yy", "ø": "oe", "œ": "oeh", "ʁ": "rh", "ɲ": "ny", "ɑ̃": "aa", "ɔ̃": "ao", "ɛ̃": "eh"},
    "de": {"yː": "yy", "ʏ": "yy", "øː": "oe", "œ": "oeh", "ç": "hy", "x": "x", "ɔø": "oy"},
    "it": {"ɲ": "ny", "ʎ": "ly", "r": "rr", "dz": "d"},
    "pt-br": {"ɐ̃ʊ": "aw", "ɲ": "ny", "ʃ": "sh", "ʒ": "zh"},
    "nl": {"y": "yy", "øː": "oe", "ɣ": "x", "ʋ": "v", "ɛɪ": "ey"},
    "pl": {"ɨ": "ix", "ɕ": "sh", "tɕ": "ch", "ʑ": "zh", "ɲ": "ny", "ɔ̃": "ao"},
    "ru": {"y": "yy", "ɭ": "l", "tʲ": "t", "ʲ": "y", "ɕ": "sh", "ɵ": "oe"},
    "tr": {"y": "yy", "ø": "oe", "ɯ": "ix", "ɟ": "ky", "ɫ": "l"},
    "sv": {"ʉ": "yy", "yː": "yy", "øː": "oe", "ɵ": "oe", "ʂ": "sh", "sx": "sh", "ɕ": "sh"},
    "hi": {"ʈ": "t", "ɖ": "d", "ɳ": "n", "kʰ": "k", "c": "ky", "ʋ": "v", "r.": "dx"},
    "ja": {"ɯᵝ": "uu", "ɸ": "bh", "ɕ": "sh", "tɕ": "ch", "ɴ": "ng", "ä": "aa", "ç": "hy"},
    "cmn": {"y": "yy", "s.": "sh", "ts.": "ch", "tɕ": "ch", "ʐ": "zh", "χ": "x", "i.": "er", "o-": "ah"},
    "ko": {"ɯ": "ix", "tɕ": "ch", "kh": "k", "ɫ": "l", "ʌ": "ah"},
}

# (word, consonant, rounded vowel after it): the s/t/k/d/g must take the vowel's lip rounding
ROUNDING = {
    "en-us": [("soon", "s", "uw")],
    "en-gb": [("two", "t", "uw")],
    "es": [("todo", "t", "ow")],
    "fr": [("tu", "t", "yy"), ("deux", "d", "oe"), ("sœur", "s", "oeh")],
    "de": [("Tür", "t", "yy"), ("gut", "g", "uw"), ("Köln", "k", "oeh")],
    "it": [("tutto", "t", "uw")],
    "pt-br": [("todo", "t", "ow")],
    "nl": [("duur", "d", "yy"), ("deuk", "d", "oe")],
    "pl": [("tu", "t", "uw")],
    "ru": [("ту", "t", "uw")],
    "tr": [("tüp", "t", "oe"), ("dokuz", "d", "ow")],
    "sv": [("du", "d", "yy"), ("söt", "s", "oe")],
    "hi": [("तू", "t", "uw")],
    "ja": [("とても", "t", "ow")],
    "cmn": [("图", "t", "uw")],
    "ko": [("두부", "d", "uw")],
}
ROUND_SHAPES = [MOUTH_SHAPES.index(s) for s in ("oohq", "oh", "w")]


@pytest.fixture(scope="module")
def rules():
    return RuleBook.load()


def bare(symbol):
    return symbol.replace("ˈ", "").replace("ˌ", "")


@pytest.mark.parametrize("lang", LANGUAGES)
def test_every_symbol_espeak_speaks_is_mapped(rules, lang):
    ps = rules.phoneset
    _, utt = speak(" ".join(CORPORA[lang].split()), Settings(voice=lang), rules)
    assert utt.warnings == ()
    assert {p.phone for p in utt.phones} <= set(ps.ids)
    symbols = {bare(p.ipa) for p in utt.phones if p.ipa}
    unknown = {s: ps.split_ipa(s)[2] for s in symbols if ps.split_ipa(s)[2]}
    assert unknown == {}  # so no phone is the fallback for want of a mapping
    for symbol, phone in EXPECTED[lang].items():
        assert symbol in symbols, f"the {lang} corpus should make eSpeak say {symbol!r}; it said {sorted(symbols)}"
        assert phone in [p for p, _ in ps.split_ipa(symbol)[0]]


@pytest.mark.parametrize("lang", LANGUAGES)
def test_every_symbol_phonemizer_gives_is_mapped(rules, lang):
    ps = rules.phoneset
    code = PHONEMIZER_CODE.get(lang, lang)
    units = {u for word in phonemize_words(CORPORA[lang].split(), code) for u in word}
    assert len(units) >= 25
    unknown = {u: ps.split_ipa(u)[2] for u in units if ps.split_ipa(u)[2]}
    assert unknown == {}
    assert {p for u in units for p, _ in ps.split_ipa(u)[0]} <= set(ps.ids)
    # and the silent backend, which times those units, speaks the corpus without a warning
    _, utt = speak(" ".join(CORPORA[lang].split()), Settings(backend="silent", voice=code), rules)
    assert utt.warnings == () and {p.phone for p in utt.phones} <= set(ps.ids)


def test_new_phones_have_mouths_classes_and_examples(rules):
    ps = rules.phoneset
    added = ["yy", "oe", "oeh", "ix", "uu", "ny", "ly", "bh", "hy", "ky", "rr", "rh"]
    for pid in added:
        assert ps.examples[pid] and ps.durations[pid] > 0
        assert (pid in ps.classes["vowel"]) != (pid in ps.classes["consonant"])
        assert rules.visemes.recipe(pid)[0].weights.sum() == pytest.approx(1.0)
    assert {"yy", "oe", "oeh"} <= ps.classes["round_vowel"] <= ps.classes["rounded"] & ps.classes["vowel"]
    shape = lambda pid, name: rules.visemes.recipe(pid)[0].weights[MOUTH_SHAPES.index(name)]
    # y: the lips of uw, the tongue of iy; ʁ is made at the k place; a trill has no lip rounding
    assert shape("yy", "oohq") > 0 and shape("yy", "i") > 0
    assert shape("rh", "k") >= 0.5 and shape("rr", "r") == 0


def test_modifiers_that_do_not_change_the_mouth_are_dropped_and_others_kept(rules):
    ps = rules.phoneset
    phones = lambda s: [p for p, _ in ps.split_ipa(s)[0]]
    assert phones("ɑ5") == ["aa"] and phones("ˈuo2") == ["uw", "ow"]       # Mandarin tone digits
    assert phones("ɑɜ") == ["aa"]                                          # tone 2 spelt ɜ: not the er vowel
    assert phones("kʰ") == ["k"] and phones("ɖʰ") == ["d"]                 # aspiration
    assert phones("ɑ̃") == ["aa"] and phones("\u0169") == ["uw"]            # nasal vowels, also precomposed ũ
    assert phones("tʲ") == ["t"] and phones("ʲ") == ["y"]                  # palatalized t; a ʲ event of its own
    assert phones("o-") == ["ah"] and phones("s.") == ["sh"]               # eSpeak marks that change the mouth
    assert ps.split_ipa("(en)") == ([], None, [])                          # a language switch is no phone
    assert ps.split_ipa("(piqd)") == ([], None, [])                        # also to Klingon's 4-letter code
    # a diacritic that changes the lips is never dropped silently
    assert ps.split_ipa("e\u0339")[2] == ["\u0339"]


@pytest.mark.parametrize("lang", LANGUAGES)
def test_rounded_vowels_set_off_the_rounding_rules(rules, lang):
    ps = rules.phoneset
    bw = next(r for r in rules.coarticulation.rules if r.name == "Round-Vowels-bw")
    for word, consonant, vowel in ROUNDING[lang]:
        assert vowel in ps.classes["round_vowel"]
        perf = perform(word, Settings(voice=lang), rules)
        phones = [p.phone for p in perf.utterance.phones]
        i = next((i for i in range(len(phones) - 1) if phones[i:i + 2] == [consonant, vowel]), None)
        assert i is not None, f"{lang} {word!r}: no {consonant} {vowel} in {phones}"
        before = perf.mouth[i].segments[0].weights
        after = perf.coarticulated[i].segments[0].weights
        source = perf.mouth[i + 1].segments[0].weights
        np.testing.assert_allclose(after, (1 - bw.strength) * before + bw.strength * source)
        assert after[ROUND_SHAPES].sum() > before[ROUND_SHAPES].sum() + 0.2, f"{lang} {word!r}: {consonant} not rounded"
        off = animate(perf.script, perf.utterance, Settings(voice=lang, disabled_rules=("Round-Vowels-bw",)), rules)
        np.testing.assert_allclose(off.coarticulated[i].segments[0].weights, before)


@pytest.mark.parametrize("voice, text", [("es", "Tres tristes tigres. ¿Dónde está la biblioteca?"),
                                         ("cmn", "你好！今天天气很好。")], ids=["es", "cmn"])
def test_cli_voice_writes_only_phone_ids(rules, tmp_path, capsys, voice, text):
    assert main(["--text", text, "--voice", voice, "--out", str(tmp_path)]) == 0
    assert "warning" not in capsys.readouterr().err
    doc = json.loads((tmp_path / "animation.json").read_text())
    assert doc["phones"] and {p["phone"] for p in doc["phones"]} <= set(rules.phoneset.ids)
    assert len({p["phone"] for p in doc["phones"]}) > 5
