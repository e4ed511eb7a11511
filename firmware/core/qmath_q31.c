/* qmath_q31.c - fixed-point helpers (see qmath_q31.h for formats and bounds).
 * Tables generated offline in double precision and rounded. */
#include "qmath_q31.h"

/* sqrt(m), m = 0.5 + i/256, Q8.24 (rounded) */
static const uint32_t k_sqrt_tab[129] = {
    11863283u, 11909534u, 11955606u, 12001501u, 12047221u, 12092768u,
    12138145u, 12183352u, 12228392u, 12273267u, 12317979u, 12362529u,
    12406919u, 12451150u, 12495225u, 12539145u, 12582912u, 12626527u,
    12669992u, 12713308u, 12756478u, 12799501u, 12842381u, 12885118u,
    12927713u, 12970169u, 13012486u, 13054666u, 13096710u, 13138620u,
    13180396u, 13222040u, 13263554u, 13304938u, 13346194u, 13387322u,
    13428325u, 13469203u, 13509957u, 13550588u, 13591098u, 13631488u,
    13671758u, 13711910u, 13751945u, 13791864u, 13831667u, 13871357u,
    13910933u, 13950396u, 13989749u, 14028991u, 14068123u, 14107147u,
    14146064u, 14184873u, 14223577u, 14262176u, 14300670u, 14339061u,
    14377350u, 14415537u, 14453623u, 14491609u, 14529495u, 14567283u,
    14604974u, 14642567u, 14680064u, 14717465u, 14754772u, 14791985u,
    14829104u, 14866131u, 14903065u, 14939908u, 14976661u, 15013324u,
    15049897u, 15086382u, 15122778u, 15159087u, 15195310u, 15231446u,
    15267497u, 15303463u, 15339344u, 15375142u, 15410857u, 15446489u,
    15482039u, 15517508u, 15552895u, 15588203u, 15623431u, 15658579u,
    15693649u, 15728640u, 15763554u, 15798390u, 15833150u, 15867834u,
    15902442u, 15936975u, 15971434u, 16005818u, 16040128u, 16074366u,
    16108530u, 16142622u, 16176643u, 16210592u, 16244470u, 16278277u,
    16312014u, 16345682u, 16379281u, 16412811u, 16446272u, 16479665u,
    16512991u, 16546250u, 16579442u, 16612568u, 16645628u, 16678622u,
    16711551u, 16744416u, 16777216u,
};

/* m^(2/3), m = 0.5 + i/256, Q8.24 (rounded) */
static const uint32_t k_pow23_tab[129] = {
    10568984u, 10623959u, 10678793u, 10733486u, 10788040u, 10842456u,
    10896737u, 10950882u, 11004894u, 11058774u, 11112522u, 11166141u,
    11219632u, 11272995u, 11326233u, 11379345u, 11432334u, 11485201u,
    11537946u, 11590570u, 11643076u, 11695463u, 11747734u, 11799888u,
    11851927u, 11903853u, 11955665u, 12007365u, 12058954u, 12110433u,
    12161803u, 12213065u, 12264219u, 12315267u, 12366209u, 12417047u,
    12467781u, 12518411u, 12568940u, 12619367u, 12669693u, 12719920u,
    12770048u, 12820078u, 12870010u, 12919846u, 12969585u, 13019230u,
    13068780u, 13118236u, 13167599u, 13216870u, 13266049u, 13315137u,
    13364135u, 13413043u, 13461862u, 13510593u, 13559236u, 13607792u,
    13656261u, 13704645u, 13752943u, 13801157u, 13849287u, 13897333u,
    13945296u, 13993177u, 14040976u, 14088694u, 14136331u, 14183888u,
    14231366u, 14278764u, 14326084u, 14373326u, 14420490u, 14467578u,
    14514589u, 14561524u, 14608383u, 14655167u, 14701877u, 14748513u,
    14795075u, 14841564u, 14887980u, 14934324u, 14980596u, 15026797u,
    15072927u, 15118986u, 15164975u, 15210895u, 15256746u, 15302527u,
    15348241u, 15393886u, 15439464u, 15484974u, 15530418u, 15575796u,
    15621107u, 15666353u, 15711533u, 15756649u, 15801700u, 15846688u,
    15891611u, 15936471u, 15981268u, 16026002u, 16070674u, 16115283u,
    16159832u, 16204318u, 16248744u, 16293109u, 16337414u, 16381659u,
    16425844u, 16469970u, 16514037u, 16558045u, 16601995u, 16645887u,
    16689720u, 16733497u, 16777216u,
};

/* 1/m, m = 0.5 + i/512, Q11.21, each node lowered by half the chord error
 * of linear interpolation there, h^2 f''(m) / 16 (interpolated: within
 * +-2.3e-6 relative, measured) */
static const uint32_t k_recip_tab[257] = {
    4194296u, 4177976u, 4161782u, 4145714u, 4129769u, 4113946u,
    4098244u, 4082661u, 4067197u, 4051849u, 4036616u, 4021498u,
    4006492u, 3991598u, 3976815u, 3962140u, 3947574u, 3933114u,
    3918759u, 3904509u, 3890363u, 3876318u, 3862374u, 3848531u,
    3834786u, 3821139u, 3807589u, 3794135u, 3780775u, 3767509u,
    3754336u, 3741255u, 3728265u, 3715364u, 3702553u, 3689829u,
    3677193u, 3664643u, 3652178u, 3639798u, 3627501u, 3615287u,
    3603155u, 3591105u, 3579134u, 3567244u, 3555432u, 3543698u,
    3532041u, 3520460u, 3508956u, 3497526u, 3486170u, 3474888u,
    3463679u, 3452542u, 3441476u, 3430481u, 3419556u, 3408700u,
    3397913u, 3387194u, 3376542u, 3365958u, 3355439u, 3344986u,
    3334598u, 3324274u, 3314014u, 3303817u, 3293683u, 3283610u,
    3273599u, 3263649u, 3253759u, 3243929u, 3234158u, 3224446u,
    3214792u, 3205196u, 3195657u, 3186174u, 3176747u, 3167377u,
    3158061u, 3148800u, 3139593u, 3130439u, 3121339u, 3112292u,
    3103297u, 3094354u, 3085462u, 3076621u, 3067831u, 3059090u,
    3050400u, 3041758u, 3033166u, 3024622u, 3016126u, 3007677u,
    2999276u, 2990921u, 2982613u, 2974351u, 2966135u, 2957964u,
    2949837u, 2941756u, 2933718u, 2925724u, 2917774u, 2909867u,
    2902002u, 2894180u, 2886400u, 2878662u, 2870965u, 2863309u,
    2855694u, 2848119u, 2840584u, 2833089u, 2825634u, 2818218u,
    2810840u, 2803501u, 2796200u, 2788937u, 2781712u, 2774524u,
    2767374u, 2760259u, 2753182u, 2746141u, 2739135u, 2732165u,
    2725231u, 2718332u, 2711467u, 2704637u, 2697842u, 2691080u,
    2684352u, 2677658u, 2670997u, 2664370u, 2657775u, 2651212u,
    2644682u, 2638184u, 2631718u, 2625284u, 2618881u, 2612509u,
    2606168u, 2599857u, 2593577u, 2587328u, 2581108u, 2574919u,
    2568759u, 2562628u, 2556526u, 2550454u, 2544410u, 2538395u,
    2532408u, 2526450u, 2520519u, 2514616u, 2508741u, 2502893u,
    2497072u, 2491279u, 2485512u, 2479772u, 2474058u, 2468370u,
    2462709u, 2457074u, 2451464u, 2445880u, 2440321u, 2434787u,
    2429279u, 2423795u, 2418336u, 2412901u, 2407491u, 2402105u,
    2396744u, 2391406u, 2386091u, 2380801u, 2375534u, 2370290u,
    2365069u, 2359871u, 2354696u, 2349543u, 2344413u, 2339305u,
    2334220u, 2329157u, 2324115u, 2319095u, 2314097u, 2309121u,
    2304166u, 2299232u, 2294319u, 2289427u, 2284556u, 2279705u,
    2274875u, 2270066u, 2265277u, 2260508u, 2255759u, 2251030u,
    2246321u, 2241631u, 2236961u, 2232310u, 2227679u, 2223067u,
    2218474u, 2213899u, 2209344u, 2204808u, 2200289u, 2195790u,
    2191309u, 2186846u, 2182401u, 2177974u, 2173565u, 2169174u,
    2164801u, 2160445u, 2156107u, 2151786u, 2147483u, 2143196u,
    2138927u, 2134675u, 2130439u, 2126220u, 2122018u, 2117833u,
    2113664u, 2109511u, 2105375u, 2101255u, 2097151u,
};

/* m^(5/3), m = 0.5 + i/512, Q9.23, nodes lowered likewise (interpolated:
 * within +-1.6e-6 relative, measured) */
static const uint32_t k_pow53_tab[257] = {
    2642243u, 2659468u, 2676737u, 2694051u, 2711409u, 2728813u,
    2746260u, 2763752u, 2781289u, 2798870u, 2816495u, 2834164u,
    2851878u, 2869635u, 2887437u, 2905283u, 2923172u, 2941106u,
    2959083u, 2977104u, 2995169u, 3013278u, 3031430u, 3049626u,
    3067865u, 3086148u, 3104475u, 3122844u, 3141257u, 3159713u,
    3178213u, 3196756u, 3215341u, 3233970u, 3252642u, 3271357u,
    3290115u, 3308915u, 3327759u, 3346645u, 3365574u, 3384546u,
    3403560u, 3422617u, 3441716u, 3460858u, 3480042u, 3499269u,
    3518538u, 3537850u, 3557203u, 3576599u, 3596037u, 3615517u,
    3635040u, 3654604u, 3674210u, 3693858u, 3713548u, 3733280u,
    3753054u, 3772869u, 3792727u, 3812625u, 3832566u, 3852548u,
    3872572u, 3892637u, 3912743u, 3932891u, 3953081u, 3973311u,
    3993583u, 4013897u, 4034251u, 4054647u, 4075083u, 4095561u,
    4116080u, 4136640u, 4157241u, 4177882u, 4198565u, 4219288u,
    4240052u, 4260857u, 4281703u, 4302589u, 4323516u, 4344484u,
    4365492u, 4386541u, 4407630u, 4428759u, 4449929u, 4471140u,
    4492390u, 4513681u, 4535013u, 4556384u, 4577796u, 4599247u,
    4620739u, 4642271u, 4663843u, 4685455u, 4707106u, 4728798u,
    4750530u, 4772301u, 4794112u, 4815963u, 4837854u, 4859785u,
    4881755u, 4903764u, 4925814u, 4947903u, 4970031u, 4992199u,
    5014406u, 5036653u, 5058939u, 5081264u, 5103629u, 5126033u,
    5148476u, 5170958u, 5193480u, 5216041u, 5238641u, 5261279u,
    5283957u, 5306674u, 5329430u, 5352225u, 5375059u, 5397931u,
    5420843u, 5443793u, 5466782u, 5489810u, 5512876u, 5535981u,
    5559125u, 5582307u, 5605528u, 5628788u, 5652085u, 5675422u,
    5698797u, 5722210u, 5745662u, 5769152u, 5792680u, 5816247u,
    5839852u, 5863495u, 5887176u, 5910896u, 5934653u, 5958449u,
    5982283u, 6006154u, 6030064u, 6054012u, 6077998u, 6102022u,
    6126083u, 6150183u, 6174320u, 6198495u, 6222708u, 6246959u,
    6271247u, 6295573u, 6319937u, 6344338u, 6368777u, 6393253u,
    6417767u, 6442319u, 6466908u, 6491534u, 6516198u, 6540899u,
    6565638u, 6590414u, 6615227u, 6640078u, 6664966u, 6689891u,
    6714853u, 6739852u, 6764889u, 6789963u, 6815073u, 6840221u,
    6865406u, 6890628u, 6915887u, 6941183u, 6966516u, 6991885u,
    7017292u, 7042735u, 7068216u, 7093733u, 7119286u, 7144877u,
    7170504u, 7196168u, 7221869u, 7247606u, 7273380u, 7299190u,
    7325037u, 7350921u, 7376841u, 7402797u, 7428790u, 7454819u,
    7480885u, 7506987u, 7533126u, 7559301u, 7585512u, 7611759u,
    7638043u, 7664363u, 7690719u, 7717111u, 7743540u, 7770005u,
    7796505u, 7823042u, 7849615u, 7876224u, 7902869u, 7929549u,
    7956266u, 7983019u, 8009808u, 8036632u, 8063492u, 8090389u,
    8117321u, 8144289u, 8171292u, 8198332u, 8225407u, 8252517u,
    8279664u, 8306846u, 8334064u, 8361317u, 8388606u,
};

/* m^(3/2), m = 0.5 + i/512, Q9.23, nodes lowered likewise (interpolated:
 * within +-1.3e-6 relative, measured) */
static const uint32_t k_pow32_tab[257] = {
    2965819u, 2983213u, 3000642u, 3018105u, 3035601u, 3053131u,
    3070694u, 3088292u, 3105922u, 3123586u, 3141283u, 3159014u,
    3176778u, 3194575u, 3212405u, 3230268u, 3248165u, 3266094u,
    3284056u, 3302051u, 3320078u, 3338138u, 3356231u, 3374357u,
    3392515u, 3410705u, 3428928u, 3447183u, 3465471u, 3483790u,
    3502142u, 3520526u, 3538942u, 3557390u, 3575870u, 3594382u,
    3612925u, 3631501u, 3650108u, 3668747u, 3687417u, 3706119u,
    3724853u, 3743618u, 3762414u, 3781242u, 3800101u, 3818991u,
    3837913u, 3856866u, 3875849u, 3894864u, 3913910u, 3932987u,
    3952094u, 3971233u, 3990402u, 4009602u, 4028833u, 4048094u,
    4067386u, 4086708u, 4106061u, 4125445u, 4144859u, 4164303u,
    4183777u, 4203282u, 4222817u, 4242382u, 4261978u, 4281603u,
    4301258u, 4320944u, 4340659u, 4360404u, 4380179u, 4399984u,
    4419819u, 4439683u, 4459577u, 4479501u, 4499454u, 4519437u,
    4539449u, 4559491u, 4579562u, 4599662u, 4619792u, 4639951u,
    4660140u, 4680357u, 4700604u, 4720880u, 4741185u, 4761518u,
    4781881u, 4802273u, 4822694u, 4843143u, 4863622u, 4884129u,
    4904665u, 4925230u, 4945823u, 4966445u, 4987095u, 5007774u,
    5028482u, 5049218u, 5069982u, 5090775u, 5111596u, 5132446u,
    5153323u, 5174229u, 5195164u, 5216126u, 5237116u, 5258135u,
    5279181u, 5300256u, 5321358u, 5342489u, 5363647u, 5384834u,
    5406048u, 5427289u, 5448559u, 5469856u, 5491181u, 5512534u,
    5533914u, 5555322u, 5576757u, 5598220u, 5619710u, 5641228u,
    5662773u, 5684346u, 5705945u, 5727572u, 5749227u, 5770908u,
    5792617u, 5814353u, 5836116u, 5857906u, 5879723u, 5901567u,
    5923439u, 5945337u, 5967262u, 5989214u, 6011192u, 6033198u,
    6055230u, 6077289u, 6099375u, 6121488u, 6143627u, 6165793u,
    6187985u, 6210204u, 6232450u, 6254722u, 6277020u, 6299345u,
    6321696u, 6344074u, 6366478u, 6388908u, 6411365u, 6433848u,
    6456357u, 6478892u, 6501454u, 6524041u, 6546655u, 6569295u,
    6591960u, 6614652u, 6637370u, 6660114u, 6682883u, 6705679u,
    6728500u, 6751347u, 6774220u, 6797119u, 6820043u, 6842994u,
    6865970u, 6888971u, 6911998u, 6935051u, 6958130u, 6981233u,
    7004363u, 7027518u, 7050698u, 7073904u, 7097135u, 7120392u,
    7143674u, 7166981u, 7190314u, 7213671u, 7237054u, 7260463u,
    7283896u, 7307355u, 7330838u, 7354347u, 7377881u, 7401440u,
    7425024u, 7448633u, 7472267u, 7495926u, 7519610u, 7543318u,
    7567052u, 7590810u, 7614594u, 7638402u, 7662234u, 7686092u,
    7709974u, 7733881u, 7757812u, 7781769u, 7805749u, 7829755u,
    7853785u, 7877839u, 7901918u, 7926022u, 7950150u, 7974302u,
    7998479u, 8022680u, 8046905u, 8071155u, 8095429u, 8119728u,
    8144050u, 8168397u, 8192768u, 8217164u, 8241583u, 8266027u,
    8290495u, 8314987u, 8339503u, 8364043u, 8388606u,
};

/* sin(pi/2 x) = x (S0 + S1 z + S2 z^2 + S3 z^3), z = x^2, |x| <= 1/2, Q1.30
 * coefficients (x and z in Q0.32);
 * least-squares on Chebyshev nodes, max error 1.2e-9 in exact arithmetic. */
#define S0 1686629690
#define S1 (-693597423)
#define S2 85551343
#define S3 (-4930918)
/* cos(pi/2 x) = C0 + C1 z + ... + C4 z^4, Q1.30, max error 5e-11. */
#define C0 1073741824
#define C1 (-1324675869)
#define C2 272375234
#define C3 (-22398330)
#define C4 970265

/* leading zeros of a nibble (4 for 0): 16 bytes where a byte table took 256
 * (the M0 image's flash budget) */
static const uint8_t k_clz4[16] = {4, 3, 2, 2, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0};

unsigned q_clz32(uint32_t x)
{
    unsigned n;
    if (x >= 0x00010000u) {
        n = (x >= 0x01000000u) ? 0u : 8u;
    } else {
        n = (x >= 0x00000100u) ? 16u : 24u; /* x = 0: 24 + 4 + 4 */
    }
    if (((x << n) >> 28) == 0u) {
        n += 4u;
    }
    return n + k_clz4[(x << n) >> 28];
}

int32_t q_mulhi(int32_t a, int32_t b)
{
    return q_mulhi_inl(a, b);
}

int32_t q_mulhi_su(int32_t a, uint32_t b)
{
    return q_mulhi_su_inl(a, b);
}

uint32_t q_umulhi(uint32_t a, uint32_t b)
{
    return q_umulhi_inl(a, b);
}

int q_gain_make(q_gain_t *g, int32_t c, unsigned fc, unsigned fx, unsigned fr)
{
    g->m = 0u;
    g->sh = 0;
    g->neg = c < 0 ? 1u : 0u;
    if (c == 0) {
        return 0;
    }
    const uint32_t a = q_absu(c);
    const unsigned n = q_clz32(a);
    /* x c 2^(fr-fx-fc) = x (m 2^-32) 2^(32 - n + fr - fx - fc) */
    const int sh = 32 - (int)n + (int)fr - (int)fx - (int)fc;
    if (sh < -63 || sh > 31) {
        g->neg = 0u;
        return -1;
    }
    g->m = a << n;
    g->sh = (int8_t)sh;
    return 0;
}

uint32_t q_isqrt32(uint32_t x)
{
    uint32_t op = x, res = 0u, one = 1u << 30;
    while (one > op) {
        one >>= 2;
    }
    while (one != 0u) {
        if (op >= res + one) {
            op -= res + one;
            res = (res >> 1) + one;
        } else {
            res >>= 1;
        }
        one >>= 2;
    }
    return res;
}

uint32_t q_icbrt32(uint32_t x)
{
    uint32_t y = 0u;
    for (int s = 30; s >= 0; s -= 3) {
        y = 2u * y;
        const uint32_t b = 3u * y * (y + 1u) + 1u; /* y < 2^11: no wrap */
        /* x >= b 2^s  <=>  floor(x / 2^s) >= b: the shifted b is only formed
         * when it is <= x, so it never wraps */
        if ((x >> s) >= b) {
            x -= b << s;
            y++;
        }
    }
    return y;
}

/* Linear interpolation in a 129-entry table over m in [2^31, 2^32) (the
 * mantissa m/2^32 in [0.5, 1)), for increasing tables with deltas < 2^16. */
static inline uint32_t interp_up(const uint32_t *t, uint32_t m)
{
    const uint32_t i = (m >> 24) - 128u;
    const uint32_t f = (m >> 8) & 0xFFFFu;
    return t[i] + (((t[i + 1u] - t[i]) * f) >> 16);
}

/* the same for the 257-entry tables (m/2^32 = 0.5 + i/512 + ...) */
static inline uint32_t interp_up257(const uint32_t *t, uint32_t m)
{
    const uint32_t i = (m >> 23) - 256u;
    const uint32_t f = (m >> 7) & 0xFFFFu;
    return t[i] + (((t[i + 1u] - t[i]) * f) >> 16);
}

/* 2^53 / m for m in [2^31, 2^32) from the table alone, Q21 in (2^21, 2^22]:
 * relative error within +-2.3e-6 (interpolation and rounding, measured). */
static inline uint32_t recip_q21(uint32_t m)
{
    const uint32_t i = (m >> 23) - 256u;
    const uint32_t f = (m >> 7) & 0xFFFFu;
    return k_recip_tab[i] - (((k_recip_tab[i] - k_recip_tab[i + 1u]) * f) >> 16);
}

/* the same in Q30, (2^30, 2^31] */
static inline uint32_t recip_seed(uint32_t m)
{
    return recip_q21(m) << 9;
}

/* the seed and one Newton step r <- r + r (1 - m r) (one q_umulhi and one
 * 16x15-bit product); within about 2 LSB of the exact value (init-time
 * q_recip / q_div / q_rsqrt). */
static uint32_t recip_mant(uint32_t m)
{
    const uint32_t r0 = recip_seed(m);
    /* m r0 = 2^62 (1 + d), |d| < 2^-15: hi = floor(m r0 / 2^32) = 2^30 + O(2^15) */
    const int32_t e32 = q_u2s((uint32_t)Q_ONE30 - q_umulhi(m, r0)) - (((m * r0) != 0u) ? 1 : 0);
    /* e32 = floor((2^62 - m r0) / 2^32), |e32| < 2^15 */
    const int64_t r1 = (int64_t)r0 + q_asr32((int32_t)(r0 >> 16) * e32, 14);
    return r1 > (int64_t)0x80000000u ? 0x80000000u : (uint32_t)r1;
}

/* round(v / 2^s) for s > 0, v * 2^-s for s < 0, saturated to INT32_MAX; v >= 0. */
static int32_t shr_round_sat(uint64_t v, int s)
{
    if (s > 0) {
        if (s >= 64) {
            return 0;
        }
        v = (v >> (s - 1)) + 1u;
        v >>= 1;
    } else if (s < 0) {
        if (s <= -32 || v > ((uint64_t)INT32_MAX >> (unsigned)(-s))) {
            return v == 0u ? 0 : INT32_MAX;
        }
        v <<= (unsigned)(-s);
    }
    return v > (uint64_t)INT32_MAX ? INT32_MAX : (int32_t)v;
}

/* the same for a 32-bit v < 2^31 (hot path, no int64) */
static inline int32_t shr_round_sat32(uint32_t v, int s)
{
    if (s > 0) {
        return s >= 32 ? 0 : (int32_t)(((v >> (s - 1)) + 1u) >> 1);
    }
    if (s < 0) {
        const unsigned k = (unsigned)(-s);
        return (k >= 31u || v > (0x7FFFFFFFu >> k)) ? (v == 0u ? 0 : INT32_MAX) : (int32_t)(v << k);
    }
    return (int32_t)v;
}

uint32_t q_ratio_u(uint32_t a, uint32_t d)
{
    if (d == 0u) {
        return 0u;
    }
    if (a >= d) {
        return (uint32_t)Q_ONE30;
    }
    const unsigned sh = q_clz32(d);
    const uint32_t r = recip_seed(d << sh); /* 2^62 / (d 2^sh) (1 +- 2.3e-6) */
    const uint32_t b = d - a;
    if (a <= b) {
        /* (a 2^sh) r / 2^32 = a/d 2^30; a < d: no bit lost by the shift */
        return q_umulhi_inl(a << sh, r);
    }
    /* 1 - (d - a)/d: the table error now scales with 1 - a/d */
    return (uint32_t)Q_ONE30 - q_umulhi_inl(b << sh, r);
}

int32_t q_sg(int32_t t, int32_t eps)
{
    if (eps <= 0) {
        return (t > 0) ? Q_ONE30 : ((t < 0) ? -Q_ONE30 : 0);
    }
    const uint32_t a = q_absu(t);
    const uint32_t s = q_ratio_u(a, a + (uint32_t)eps); /* <= 2^31 + 2^31 - 1: no wrap */
    return t < 0 ? -(int32_t)s : (int32_t)s;
}

/* |c| 2^e as (m, x) with m in [2^31, 2^32): c 2^e = (m / 2^32) 2^x; c > 0 */
static uint32_t norm64(uint64_t c, int *x)
{
    int n = 0;
    while (c >= ((uint64_t)1 << 32)) {
        c >>= 1; /* init time only: truncation < 2^-31 relative */
        n++;
    }
    const unsigned z = q_clz32((uint32_t)c);
    *x = 32 + n - (int)z;
    return (uint32_t)c << z;
}

int q_powsg_make(q_powsg_t *k, int half, int32_t l, unsigned fl, int32_t eps, unsigned fin,
                 unsigned fout)
{
    /* 2^(r/3), 2^(r/2) in Q31 */
    static const uint32_t k_r3[3] = {0x80000000u, 2705659852u, 3408917802u};
    static const uint32_t k_r2[2] = {0x80000000u, 3037000500u};
    if (l <= 0 || eps < 0 || fin > 31u || fl > 31u || fout > 31u) {
        return -1;
    }
    const unsigned nl = q_clz32((uint32_t)l);
    const uint32_t ln = (uint32_t)l << nl; /* l = (ln / 2^32) 2^(32 - nl - fl) */
    for (unsigned r = 0; r < 3u; r++) {
        const uint32_t c = half ? k_r2[r & 1u] : k_r3[r];
        const uint32_t u = q_umulhi(ln, c); /* ln c / 2^32 in [2^30, 2^32) */
        const unsigned nu = q_clz32(u);
        /* l 2^(r/3) = (km / 2^32) 2^ke, ke = 33 - nu - nl - fl; see q_powsg_raw
         * for the shift: S = ke + q + sd + fin + fout - 125 */
        k->km[r] = u << nu;
        k->ks[r] = (int16_t)(33 - (int)nu - (int)nl - (int)fl + (int)fin + (int)fout - 126);
    }
    k->eps = (uint32_t)eps;
    k->ce = (uint8_t)q_clz32((uint32_t)eps);
    k->en = eps > 0 ? (uint32_t)eps << k->ce : 0u;
    k->half = half ? 1u : 0u;
    k->fin = (uint8_t)fin;
    return 0;
}

uint32_t q_powsg_raw(uint32_t a, const q_powsg_t *k, int *s)
{
    if (a == 0u) {
        *s = 0;
        return 0u;
    }
    /* a = (m / 2^32) 2^E, E = 32 - sh - fin */
    const unsigned sh = q_clz32(a);
    const uint32_t m = a << sh;
    const int e = 32 - (int)sh - (int)k->fin; /* in [-30, 32] */
    int q, r;
    uint32_t tv;
    if (k->half) {
        /* (3/2) E = q - 64 + r/2 with t = 3E + 128 in [38, 224] */
        const int t = 3 * e + 128;
        q = t >> 1;
        r = t & 1;
        tv = interp_up257(k_pow32_tab, m); /* (m/2^32)^(3/2), Q23, <= 2^23 */
    } else {
        /* (5/3) E = q - 64 + r/3 with t = 5E + 192 in [42, 352] */
        const int t = 5 * e + 192;
        q = (t * 43691) >> 17; /* floor(t/3), exact for 0 <= t < 2^15 */
        r = t - 3 * q;
        tv = interp_up257(k_pow53_tab, m); /* (m/2^32)^(5/3), Q23, <= 2^23 */
    }
    /* 1 / (a + eps): d = a + eps = (dm / 2^32) 2^(32 - sd - fin) (<= 2^32 - 1).
     * Normalised from the normalisation already at hand: a's if a >= eps,
     * eps's (prepared) else; the sum of the two shifted terms is < 2^33 and
     * even when it carries (both are multiples of 2^sh, sh >= 1 then), so
     * halving it is exact */
    uint32_t lo, dm;
    unsigned sd;
    if (a >= k->eps) {
        lo = m;
        dm = m + (k->eps << sh); /* eps <= a: no bit lost */
        sd = sh;
    } else {
        lo = a << k->ce; /* a < eps: no bit lost */
        dm = lo + k->en;
        sd = k->ce;
    }
    if (dm < lo) { /* carried out of 32 bits */
        dm = (dm >> 1) | 0x80000000u;
        sd--;
    }
    const uint32_t rs = recip_seed(dm); /* 2^62 / dm (1 +- 2.3e-6), (2^30, 2^31] */
    const uint32_t v1 = q_umulhi_inl(tv << 8, k->km[r]);
    const uint32_t v2 = q_umulhi_inl(v1 << 1, rs); /* v1 rs / 2^31 <= v1 < 2^31 */
    /* v2 = (m/2^32)^(p+1) (km/2^32) (2^32/dm) 2^30 (+- the table errors), and
     * the result l |a|^(p+1) / (a + eps) in Q(fout) is v2 2^S,
     * S = ke + (q - 64) + (sd + fin - 32) - 30 + fout = ks + q + sd */
    *s = (int)k->ks[r] + q + (int)sd;
    return v2;
}

int q_sgk_make(q_sgk_t *k, int32_t c, unsigned fc, int32_t eps, unsigned fin, unsigned fout)
{
    (void)fin; /* a and eps share it: only their ratio matters */
    if (c <= 0 || eps < 0 || fc > 62u || fout > 62u) {
        return -1;
    }
    if (q_gain_make(&k->g, c, fc, 30u, fout) != 0) {
        return -1;
    }
    /* c in Q(fout), rounded (init time: int64) */
    const int sh = (int)fout - (int)fc;
    int64_t co = sh >= 0 ? ((int64_t)c << sh) : (((int64_t)c + ((int64_t)1 << (-sh - 1))) >> -sh);
    k->cout = co > INT32_MAX ? INT32_MAX : (int32_t)co;
    k->eps = (uint32_t)eps;
    k->kte = 0u;
    k->ste = 0;
    if (eps > 0) {
        /* c eps / d in Q(fout) = c eps 2^sd rs 2^(fout - fc - 62): c eps = (kte/2^32) 2^x */
        int x;
        k->kte = norm64((uint64_t)c * (uint64_t)eps, &x);
        k->ste = (int16_t)(x + (int)fout - (int)fc - 30 - 32);
    }
    return 0;
}

int32_t q_sgk(uint32_t a, const q_sgk_t *k)
{
    if (a == 0u) {
        return 0;
    }
    if (k->eps == 0u) {
        return k->cout;
    }
    const uint32_t d = a + k->eps; /* <= 2^32 - 1 */
    const unsigned sd = q_clz32(d);
    const uint32_t rs = recip_seed(d << sd); /* 2^62 / (d 2^sd) (1 +- 2.3e-6) */
    if (a >= k->eps) {
        /* c - c eps / d: the subtracted term is <= c / 2 (1 + 2.3e-6) */
        const int32_t sub = q_shl_round_sat(q_umulhi_inl(k->kte, rs) >> 1, (int)k->ste + (int)sd + 1);
        return sub >= k->cout ? 0 : k->cout - sub;
    }
    /* c a / d: a / d in Q30 (a < d), then the gain */
    return q_gain((int32_t)q_umulhi_inl(a << sd, rs), &k->g);
}

int32_t q_recip(int32_t x, unsigned fin, unsigned fout)
{
    if (x == 0) {
        return INT32_MAX;
    }
    const uint32_t ax = q_absu(x);
    const unsigned sh = q_clz32(ax);
    const uint32_t r = recip_mant(ax << sh);
    /* 1/(x 2^-fin) 2^fout = 2^(fin+sh+fout) / (ax << sh) = r 2^(fin+sh+fout-62) */
    const int32_t v = shr_round_sat(r, 62 - (int)fin - (int)sh - (int)fout);
    return x < 0 ? -v : v;
}

int32_t q_div(int32_t a, int32_t b, unsigned frac)
{
    if (b == 0) {
        return a > 0 ? INT32_MAX : (a < 0 ? -INT32_MAX : 0);
    }
    const uint32_t ab = q_absu(b);
    const unsigned sh = q_clz32(ab);
    const uint32_t r = recip_mant(ab << sh);
    /* a/b 2^frac = |a| r 2^(sh + frac - 62) */
    const int32_t v = shr_round_sat((uint64_t)q_absu(a) * r, 62 - (int)sh - (int)frac);
    return ((a < 0) != (b < 0)) ? -v : v;
}

int32_t q_sqrt(uint32_t x, unsigned fin, unsigned fout)
{
    if (x == 0u) {
        return 0;
    }
    const unsigned sh = q_clz32(x);
    const uint32_t m = x << sh;
    const int e = 32 - (int)sh - (int)fin; /* x 2^-fin = (m/2^32) 2^e, e in [-30, 32] */
    const int t = e + 64;
    const int j = (t >> 1) - 32; /* floor(e/2) (t >= 0) */
    const uint32_t f = interp_up(k_sqrt_tab, m); /* sqrt(m/2^32), Q24, <= 2^24 */
    /* v = f (sqrt 2 if e odd) in Q29, < 2^31 */
    const uint32_t v = (t & 1) ? q_umulhi(f << 7, 1518500250u /* sqrt2 Q30 */) : f << 5;
    return shr_round_sat32(v, 29 - j - (int)fout);
}

int32_t q_rsqrt(uint32_t x, unsigned fin, unsigned fout)
{
    if (x == 0u) {
        return INT32_MAX;
    }
    const unsigned sh = q_clz32(x);
    const uint32_t m = x << sh;
    const int e = 32 - (int)sh - (int)fin;
    const int t = e + 64;
    const int j = (t >> 1) - 32;
    const uint32_t f = interp_up(k_sqrt_tab, m); /* in [0.707, 1) 2^24: f << 8 normalised */
    const uint32_t r = recip_mant(f << 8);       /* 1/sqrt(m/2^32), Q30 */
    const uint64_t p = (t & 1) ? (uint64_t)r * 759250125u /* 1/sqrt2 Q30 */ : (uint64_t)r << 30;
    return shr_round_sat(p, 60 + j - (int)fout);
}

int32_t q_pow23(uint32_t x, unsigned fin, unsigned fout)
{
    if (x == 0u) {
        return 0;
    }
    const unsigned sh = q_clz32(x);
    const uint32_t m = x << sh;
    const int e = 32 - (int)sh - (int)fin; /* in [-30, 32] */
    const int t = e + 96;                  /* in [66, 128] */
    const int q3 = (t * 171) >> 9;         /* floor(t/3), exact for 0 <= t <= 255 */
    const int j = q3 - 32;
    const int r = t - 3 * q3;
    const uint32_t f = interp_up(k_pow23_tab, m); /* (m/2^32)^(2/3), Q24, <= 2^24 */
    /* v = f 2^(2r/3) in Q29, < 2^31 */
    const uint32_t v = (r == 0) ? f << 5
                                : q_umulhi(f << 7, (r == 1) ? 1704458901u /* 2^(2/3) Q30 */
                                                            : 2705659852u /* 2^(4/3) Q30 */);
    return shr_round_sat32(v, 29 - 2 * j - (int)fout);
}

/* The polynomials in magnitudes: every partial sum of the Horner schemes has
 * a known sign for z in [0, 1/4] (|S3| z << S2, S2 z << |S1|, ...), so each
 * step is one unsigned q_umulhi (floor; at most 1 LSB per step, all steps
 * damped by z <= 1/4 except the last).  x = the offset from the nearest
 * quadrant, Q0.32 (|x| <= 2^31), z = x^2 Q0.32 (<= 2^30). */
static inline uint32_t sin_poly(uint32_t ax, uint32_t z) /* sin(pi/2 x) for x = ax 2^-32, Q30 */
{
    uint32_t p = (uint32_t)S2 - q_umulhi_inl((uint32_t)(-S3), z); /* > 0 */
    p = (uint32_t)(-S1) - q_umulhi_inl(p, z);                      /* |S1 + ...| */
    p = (uint32_t)S0 - q_umulhi_inl(p, z);                         /* > 0 */
    return q_umulhi_inl(p, ax);
}

static inline uint32_t cos_poly(uint32_t z) /* cos(pi/2 x), Q30, in [0.70, 1] 2^30 */
{
    uint32_t p = (uint32_t)(-C3) - q_umulhi_inl((uint32_t)C4, z); /* |C3 + C4 z| */
    p = (uint32_t)C2 - q_umulhi_inl(p, z);                        /* > 0 */
    p = (uint32_t)(-C1) - q_umulhi_inl(p, z);                     /* |C1 + ...| */
    const uint32_t c = (uint32_t)C0 - q_umulhi_inl(p, z);
    return c > (uint32_t)Q_ONE30 ? (uint32_t)Q_ONE30 : c;
}

void q_sincos_turn(uint32_t ph, int32_t *s, int32_t *c)
{
    const uint32_t q = (ph + 0x20000000u) >> 30;      /* nearest quadrant */
    const uint32_t xr = (ph - (q << 30)) << 2;        /* x Q0.32, two's complement, |x| <= 1/2 */
    const int neg = xr >= 0x80000000u;
    const uint32_t ax = neg ? 0u - xr : xr;           /* |x| <= 2^31 */
    const uint32_t z = q_umulhi_inl(ax, ax);          /* Q0.32, <= 2^30 */
    const int32_t sm = (int32_t)sin_poly(ax, z);      /* <= 2^30 */
    const int32_t sn = neg ? -sm : sm;
    const int32_t cs = (int32_t)cos_poly(z);
    switch (q & 3u) {
    case 0u: *s = sn; *c = cs; break;
    case 1u: *s = cs; *c = -sn; break;
    case 2u: *s = -sn; *c = -cs; break;
    default: *s = -cs; *c = sn; break;
    }
}

int32_t q_sin_turn(uint32_t ph)
{
    const uint32_t q = (ph + 0x20000000u) >> 30;
    const uint32_t xr = (ph - (q << 30)) << 2;
    const int neg = xr >= 0x80000000u;
    const uint32_t ax = neg ? 0u - xr : xr;
    const uint32_t z = q_umulhi_inl(ax, ax);
    if (q & 1u) {
        const int32_t cs = (int32_t)cos_poly(z);
        return (q & 2u) ? -cs : cs;
    }
    const int32_t sm = (int32_t)sin_poly(ax, z);
    return ((q & 2u) != 0u) != (neg != 0) ? -sm : sm;
}

uint32_t q_rad28_to_turn(int32_t x)
{
    /* x 2^-28 / (2 pi) 2^32 = x 8/pi = x round(2^32/pi) 2^-29, rounded, mod
     * 2^32: bits 29..60 of the 64-bit product + 2^28, from its two words
     * (low word: the wrapping uint32 product; high word: q_mulhi_su) */
    const uint32_t k = 1367130551u;
    const uint32_t lo = (uint32_t)x * k;
    const uint32_t lo2 = lo + (1u << 28);
    const uint32_t hi = (uint32_t)q_mulhi_su(x, k) + (lo2 < lo ? 1u : 0u);
    return (hi << 3) | (lo2 >> 29);
}

int32_t q_sin_q28(int32_t x)
{
    return q_sin_turn(q_rad28_to_turn(x));
}
